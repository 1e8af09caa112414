"""Dask clusters (docs/errors.md, "Dask clusters").

A scheduler address is probed within one limit for the connection and the handshake
(a listener that accepts and never answers is not waited on beyond
``CONNECT_TIMEOUT_S``), a listener that answers something else is "not a Dask
scheduler", a real scheduler passes, and distributed's own output goes to the sweep's
``dask.log``, named in one line, never to the terminal. Everything here listens on
127.0.0.1 only, and the clusters are real LocalClusters.
"""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

from cli_helpers import no_traceback, pamsim

from pamsim.sweeps.cluster import CONNECT_TIMEOUT_S

DATA = Path(__file__).resolve().parent / "data"


def _spec(tmp_path: Path, controllers=("dsmc",)) -> Path:
    spec = tmp_path / "s.toml"
    listed = ", ".join(f'"{c}"' for c in controllers)
    spec.write_text('[study]\nname = "s"\nplant = "linear"\ncycles = 1\nwarmup_cycles = 0\n'
                    f'scenarios = ["sine-0.5hz"]\ncontrollers = [{listed}]\n')
    return spec


class _Listener:
    """A TCP listener on 127.0.0.1 that accepts and answers ``reply`` (or nothing)."""

    def __init__(self, reply: bytes = b"") -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.reply, self.accepted = reply, []
        threading.Thread(target=self._serve, daemon=True).start()

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.accepted.append(conn)  # kept open: a silent peer holds the socket
            if self.reply:
                conn.sendall(self.reply)

    def close(self) -> None:
        self.sock.close()
        for c in self.accepted:
            c.close()


def _refused(proc, address: str, words: str) -> None:
    assert proc.returncode == 2 and no_traceback(proc.stderr), proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1 and address in errors[0] and words in errors[0], proc.stderr


def test_a_silent_or_foreign_listener_is_refused_within_the_limit(tmp_path):
    spec = _spec(tmp_path)
    silent, junk = _Listener(), _Listener(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 8)
    try:
        run = ["sweep", spec, "--executor", "dask", "--out", "out", "--scheduler"]
        t0 = time.monotonic()
        proc = pamsim([*run, silent.address], tmp_path, timeout=120)
        waited = time.monotonic() - t0
        _refused(proc, silent.address, f"did not answer within {CONNECT_TIMEOUT_S:g} s")
        assert silent.accepted  # it was connected to, then given up on
        assert CONNECT_TIMEOUT_S <= waited < CONNECT_TIMEOUT_S + 20, waited
        proc = pamsim([*run, junk.address], tmp_path, timeout=120)
        _refused(proc, junk.address, "not a Dask scheduler")
        assert "out of memory" not in proc.stderr
    finally:
        silent.close()
        junk.close()
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_a_real_scheduler_passes_the_probe(tmp_path):
    from distributed import LocalCluster

    spec = _spec(tmp_path)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      protocol="tcp://", host="127.0.0.1", scheduler_port=0,
                      dashboard_address=None) as cluster:
        proc = pamsim(["sweep", spec, "--executor", "dask", "--out", "out", "--scheduler",
                       cluster.scheduler_address], tmp_path, timeout=120)
    assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
    assert "| sine-0.5hz | DSMC | 1 |" in proc.stdout


def test_distributeds_output_goes_to_the_folders_log(tmp_path):
    spec = _spec(tmp_path, (f"python:{DATA / 'hostile_law.py'}:Noisy", "dsmc"))
    proc = pamsim(["sweep", spec, "--executor", "dask", "--workers", "1", "--out", "out"],
                  tmp_path, timeout=180)
    assert proc.returncode == 0 and no_traceback(proc.stderr), proc.stderr
    log = tmp_path / "out" / "dask.log"
    named = [ln for ln in proc.stderr.splitlines() if "dask.log" in ln]
    assert len(named) == 1 and "out/dask.log" in named[0], proc.stderr
    assert "noise from the law" not in proc.stderr and "distributed" not in proc.stderr.replace(
        "dask.log", "")
    text = log.read_text()
    assert "noise from the law" in text and "ZeroDivisionError" in text
    assert "the law's own noise" in text
