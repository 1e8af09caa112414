"""Talking to a Dask cluster: a scheduler probed within a total limit, its logs in a file.

:func:`probe` connects to a TCP scheduler address and reads the handshake a Dask
scheduler sends as soon as it accepts a connection, all within
:data:`CONNECT_TIMEOUT_S` together: nothing listening, a listener that accepts and
never answers, and one that answers something other than a Dask handshake are each
one :class:`~pamsim.errors.ConfigError` before distributed is asked to connect
(distributed itself waits on a silent listener for as long as it keeps the socket,
and reads the first eight bytes of junk as the size of a message to allocate).

:func:`logs_to` sends what distributed and its worker processes write on the
standard error (its logging: a worker that died, a restarted nanny, tracebacks) to a
file while a cluster is in use; the command's own lines still reach the terminal.
"""

from __future__ import annotations

import contextlib
import os
import socket
import struct
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from ..checks import open_own
from ..errors import ConfigError
from ..streams import PipeSafe

__all__ = ["probe", "logs_to", "CONNECT_TIMEOUT_S", "MAX_HANDSHAKE_BYTES", "DASK_LOG"]

#: The file of a sweep's folder that receives Dask's own messages.
DASK_LOG = "dask.log"
#: How long connecting to a Dask scheduler and reading its handshake may take in all
#: [s] (distributed's own default is 30 s); a scheduler on a LAN answers in milliseconds.
CONNECT_TIMEOUT_S = 5.0
#: The largest handshake a scheduler sends [bytes]: its compression, Python version and
#: pickle protocol take tens.
MAX_HANDSHAKE_BYTES = 1 << 16


def _read(sock: socket.socket, n: int, deadline: float) -> bytes:
    """Exactly ``n`` bytes, or TimeoutError at ``deadline``, or EOFError if it closes."""
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise EOFError
        data += chunk
    return data


def _handshake(sock: socket.socket, deadline: float) -> bool:
    """The bytes the peer sends first are a Dask handshake: a frame set's size, the
    number of frames and their sizes, adding up."""
    (size,) = struct.unpack("<Q", _read(sock, 8, deadline))
    if not 16 <= size <= MAX_HANDSHAKE_BYTES:
        return False
    body = _read(sock, size, deadline)
    (frames,) = struct.unpack_from("<Q", body)
    head = 8 * (1 + frames)
    if not 1 <= frames <= 64 or head > size:
        return False
    return sum(struct.unpack_from(f"<{frames}Q", body, 8)) == size - head


def probe(address: str, host: str, port: int) -> None:
    """Connect to the scheduler at ``host:port`` and read its handshake, within
    :data:`CONNECT_TIMEOUT_S` in all; ConfigError naming ``address`` if it cannot be
    reached, does not answer in time or is not a Dask scheduler."""
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    advice = "is it running (dask scheduler)? Without --scheduler a local cluster is started"
    try:
        sock = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S)
    except OSError as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {address!r}: "
                          f"{exc.strerror or exc}; {advice}") from None
    try:
        ok = _handshake(sock, deadline)
    except TimeoutError:
        raise ConfigError(f"the Dask scheduler at {address!r} accepted the connection but "
                          f"did not answer within {CONNECT_TIMEOUT_S:g} s; {advice}") from None
    except (EOFError, OSError):
        raise ConfigError(f"{address!r} closed the connection without answering: not a "
                          f"Dask scheduler; {advice}") from None
    finally:
        sock.close()
    if not ok:
        raise ConfigError(f"{address!r} answered with something other than a Dask "
                          f"handshake: not a Dask scheduler (another service on that "
                          f"port?); {advice}")


@contextlib.contextmanager
def logs_to(path: Path, say) -> Iterator[None]:
    """While the block runs, whatever is written on file descriptor 2 (distributed's
    logging, its worker processes' output) is appended to ``path``, said once with
    ``say``; ``sys.stderr`` (the command's own lines) keeps the terminal."""
    fd = open_own(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, "Dask's log")
    say(f"Dask's own messages (its logging, its workers' output) go to {path}")
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    terminal = os.dup(2)
    old = sys.stderr
    try:
        os.dup2(fd, 2)
        sys.stderr = PipeSafe(open(terminal, "w", buffering=1, closefd=False,  # noqa: SIM115
                                   encoding=getattr(old, "encoding", None) or "utf-8",
                                   errors="backslashreplace"))
        yield
    finally:
        try:
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        sys.stderr = old
        os.dup2(terminal, 2)
        os.close(terminal)
        os.close(fd)
