"""Recording a whole run to a ``.rrd`` file (or a live viewer), and reading files back.

One recording per run, one file per recording, each carrying the default
blueprint; :func:`recording_path` names the files of ``pamsim reproduce`` as
``DIR/<scenario>_<load>kg_<controller>.rrd``.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import uuid
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import plotting
from ..errors import ConfigError, DataError, utf8
from ..loop import RunRecord
from ..outputs import replacing
from .blueprint import make_blueprint, scene_eye
from .scene import log_scene, model_digest
from .series import APPLICATION_ID, SERIES, TIMELINE, log_series, rerun_module
from .viewer import ViewerError, spawn_headless_viewer

__all__ = ["log_run", "check_recording_enabled", "rerun_disabled", "recording_path", "read_columns",
           "plot_recording", "RerunOptions", "FIGURE_PANELS", "ViewerError"]


def _model_of(plant):
    """The plant's MjModel (``plant`` may be one), or None when it has none."""
    if plant is None:
        return None
    import mujoco  # heavy: kept off the import path of pamsim

    model = getattr(plant, "model", plant)
    # a plant without MuJoCo (LinearPlant's .model is an SOPDTModel) has no scene
    return model if isinstance(model, mujoco.MjModel) else None


def _properties(record: RunRecord):
    rr = rerun_module()
    meta: dict[str, Any] = {}
    for key, value in record.meta.items():
        if isinstance(value, bool | int | float | str):
            meta[utf8(str(key))] = utf8(value) if isinstance(value, str) else value
    return rr.AnyValues(**meta) if meta else None


def _default_name(meta: Mapping[str, Any]) -> str:
    parts = [str(meta.get("scenario", meta.get("reference", "run")))]
    if isinstance(meta.get("load_kg"), int | float):
        parts.append(f"{meta['load_kg']:g} kg")
    if meta.get("controller"):
        parts.append(str(meta["controller"]))
    return utf8(" / ".join(parts))


def check_recording_enabled(what: str = "the recording") -> None:
    """ConfigError if the environment turns rerun's logging off (``RERUN=off``, ``0`` or
    ``false``): rerun would then write nothing, silently."""
    value = rerun_disabled()
    if value is not None:
        raise ConfigError(f"RERUN={value} in the environment turns rerun's logging off, so "
                          f"{what} would be empty; unset RERUN (or set RERUN=on)")


def rerun_disabled() -> str | None:
    """The value of ``RERUN`` when it turns rerun's logging off (``0``, ``off``,
    ``false``: rerun's own switch), else None."""
    value = os.environ.get("RERUN", "")
    return value if value.strip().lower() in ("0", "off", "false") else None


def log_run(record: RunRecord, *, rec=None, path: str | Path | None = None,
            spawn: bool = False, plant=None, recording_id: str | None = None,
            name: str | None = None, scene_stride: int | None = None) -> Path | None:
    """Record a finished run: all its series and, given the plant, the rig in 3D.

    Parameters
    ----------
    record : RunRecord
        The run, from :func:`pamsim.loop.run_loop`.
    rec : rerun.RecordingStream, optional
        Log into this stream (its sinks and blueprint are the caller's business);
        otherwise a new recording is made for ``path`` and/or ``spawn``.
    path : str or Path, optional
        Save the recording to this ``.rrd`` file (parents are created). rerun encodes
        it in memory and pamsim writes it whole through a temporary file, so a full
        disk leaves no cut file and its error names the file.
    spawn : bool
        Open a viewer and stream the recording to it.
    plant : Plant or mujoco.MjModel, optional
        The MuJoCo plant (anything with an ``MjModel`` as ``.model``) or its model;
        without one (no plant, or the linear plant) the recording has no 3D scene.
    recording_id : str, optional
        Recording id (default: a fresh UUID).
    name : str, optional
        Recording name shown by the viewer (default: scenario / load / controller
        from ``record.meta``, or the reference's name).
    scene_stride : int or None
        Log the 3D scene every ``scene_stride`` control periods; None (default)
        samples it at :data:`SCENE_RATE_HZ` (every 4th period at the paper's 5 ms).
        The time series always have every period.

    Returns
    -------
    Path or None
        The file written, if any.
    """
    model = _model_of(plant)
    label = name or _default_name(record.meta)
    if rec is not None:
        if path is not None or spawn:
            raise ConfigError("give either rec= or path=/spawn=, not both")
        _log_into(rec, record, model, label, scene_stride)
        return None
    out = Path(path) if path is not None else None
    if out is None and not spawn:
        raise ConfigError("log_run needs rec=, path= or spawn=True")
    check_recording_enabled(f"the recording {str(out)!r}" if out else "the recording")
    rid = recording_id or str(uuid.uuid4())
    bp = _blueprint(model)
    if out is not None:
        _save(out, record, model, label, scene_stride, rid, bp)
    if spawn:
        _stream_to_viewer(record, model, label, scene_stride, rid, bp)
    return out


#: The default blueprints built in this process, by what their camera depends on (a
#: model's :data:`EYE_FIELDS`; None: no scene).
_BLUEPRINTS: dict = {}
#: The fields of an MjModel its 3D view's camera (:func:`scene_eye`) is made of.
EYE_FIELDS = ("stat.center", "stat.extent", "body_pos", "body_quat", "body_parentid",
              "jnt_type", "jnt_axis", "jnt_bodyid", "names")


def _blueprint(model):
    """The default blueprint for ``model`` (None: no scene), built once per camera."""
    key = None if model is None else model_digest(model, EYE_FIELDS)
    if key not in _BLUEPRINTS:
        if len(_BLUEPRINTS) >= 16:
            _BLUEPRINTS.clear()
        _BLUEPRINTS[key] = (make_blueprint(scene=False) if model is None else
                            make_blueprint(scene=True, eye=scene_eye(model)))
    return _BLUEPRINTS[key]


#: How long rerun may take to encode a recording in memory [s] (a run of an hour
#: takes seconds).
ENCODE_TIMEOUT_S = 120.0


def _log_into(rec, record: RunRecord, model, label: str, scene_stride) -> None:
    rec.send_recording_name(utf8(label))
    props = _properties(record)
    if props is not None:
        rec.send_property("run", props)
    log_series(record, rec)
    if model is not None:
        log_scene(model, record, rec, stride=scene_stride)


def _save(out: Path, record, model, label, scene_stride, rid, bp) -> None:
    """The recording encoded in memory by rerun, then written by pamsim through a
    temporary file: a full disk is an OSError naming ``out`` and leaves nothing cut."""
    rr = rerun_module()
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid)
    stream = rec.binary_stream()
    rec.send_blueprint(bp, make_active=False, make_default=True)
    _log_into(rec, record, model, label, scene_stride)
    try:
        data = stream.read(flush=True, flush_timeout_sec=ENCODE_TIMEOUT_S) or b""
    except RuntimeError as exc:
        raise ViewerError(f"rerun did not encode the recording {str(out)!r}: {exc}") from None
    rec.disconnect()
    data += stream.read(flush=False) or b""
    with replacing(out) as tmp:
        tmp.write_bytes(data)


def _stream_to_viewer(record, model, label, scene_stride, rid, bp) -> None:
    """A viewer window of its own, listening on 127.0.0.1 only, and the run sent to it."""
    rr = rerun_module()
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid)
    with tempfile.NamedTemporaryFile(prefix="pamsim-viewer-", suffix=".log") as log:
        _, port = spawn_headless_viewer(Path(log.name), headless=False)
    rec.connect_grpc(f"rerun+http://127.0.0.1:{port}/proxy", default_blueprint=bp)
    _log_into(rec, record, model, label, scene_stride)
    try:
        rec.flush(timeout_sec=ENCODE_TIMEOUT_S)
    except RuntimeError as exc:  # the viewer never answered (rerun's gRPC sink)
        raise ViewerError(f"the recording could not reach rerun's viewer: {exc}") from None
    rec.disconnect()


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", str(text)).strip("-") or "x"


def recording_path(out_dir: str | Path, scenario: str, load_kg: float,
                   controller: str) -> Path:
    """File of one run of ``pamsim reproduce``: ``DIR/<scenario>_<load>kg_<controller>.rrd``.

    >>> recording_path("runs", "sine-0.5hz", 2.0, "DFISMC").as_posix()
    'runs/sine-0.5hz_2kg_DFISMC.rrd'
    """
    if not math.isfinite(load_kg) or load_kg < 0:
        raise ConfigError(f"load_kg must be a finite mass >= 0, got {load_kg!r}")
    return Path(out_dir) / f"{_slug(scenario)}_{load_kg:g}kg_{_slug(controller)}.rrd"


def read_columns(path: str | Path, entity_paths: Iterable[str] | None = None
                 ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read the scalar series of a saved recording back: path -> (t [s], values).

    Uses rerun's chunk reader (``rerun.chunk.RrdReader``); rows of several chunks
    of one entity are merged and sorted by time. Only entities with
    ``Scalars:scalars`` on the ``time`` timeline are returned.
    """
    rr = rerun_module()
    want = None if entity_paths is None else {"/" + p.strip("/") for p in entity_paths}
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        ep = chunk.entity_path
        if chunk.is_static or (want is not None and ep not in want):
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if TIMELINE not in names or "Scalars:scalars" not in names:
            continue
        t = batch.column(TIMELINE).cast("int64").to_numpy() * 1e-9
        v = batch.column("Scalars:scalars").flatten().to_numpy(zero_copy_only=False)
        parts.setdefault(ep.lstrip("/"), []).append((t, v.astype(float)))
    out = {}
    for ep, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[ep] = (t[order], v[order])
    return out


#: Panels of :func:`plot_recording`, like the blueprint's plots: title, entity paths.
FIGURE_PANELS = (
    ("Joint angle [deg]", ("joint/angle/reference", "joint/angle/measured",
                           "joint/angle/true")),
    ("Tracking error r - y [deg]", ("joint/error",)),
    ("Pressures [MPa]", ("pam/anterior/pressure/cmd", "pam/anterior/pressure/actual",
                         "pam/posterior/pressure/cmd", "pam/posterior/pressure/actual",
                         "ctrl/u")),
    ("Muscle forces [N]", ("pam/anterior/force", "pam/posterior/force")),
)


def plot_recording(path: str | Path, out_png: str | Path, *, title: str | None = None
                   ) -> Path:
    """Render a saved recording's series to a PNG, panel by panel like the blueprint.

    The data are read back from the ``.rrd`` (:func:`read_columns`), so the figure
    shows what the viewer would; names and colours are those of :data:`SERIES`.
    Panels without data are left out.
    """
    try:
        with warnings.catch_warnings():
            # a cut file also draws rerun's "no footer" warning: the error below says more
            warnings.simplefilter("ignore")
            series = read_columns(path)
    except (RuntimeError, OSError, ValueError) as exc:  # rerun's reader: damaged files
        raise DataError(f"{str(path)!r} cannot be read as a rerun recording: {exc}") from None
    if not series:
        raise DataError(f"{str(path)!r} has no scalar series on the {TIMELINE!r} timeline")
    specs = {s.path: s for s in SERIES}
    panels = [(t, [p for p in paths if p in series]) for t, paths in FIGURE_PANELS]
    panels = [(t, ps) for t, ps in panels if ps]
    fig, axes = plotting.subplots(len(panels), 1, sharex=True,
                                  figsize=(9, 2.2 * len(panels) + 0.6))
    for ax, (panel_title, paths) in zip(axes[:, 0], panels, strict=True):
        for p in paths:
            t, v = series[p]
            spec = specs[p]
            dashed = p.endswith("/cmd") or p.endswith("/reference")
            ax.plot(t, v, color=np.array(spec.color) / 255, lw=spec.width * 0.7,
                    ls="--" if dashed else "-", label=spec.name)
        ax.set_title(panel_title, fontsize=9, loc="left")
        ax.grid(**plotting.GRID)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel(f"{TIMELINE} [s]")
    fig.suptitle(title or f"rerun recording {Path(path).name}", fontsize=10)
    fig.tight_layout()
    return plotting.save(fig, out_png)


@dataclass(frozen=True)
class RerunOptions:
    """Where a run's recording goes: a file or a folder, and a live viewer or not.

    Parameters
    ----------
    path : Path, optional
        One ``.rrd`` file, or a folder for many runs (each run then goes to
        :func:`recording_path` inside it).
    spawn : bool
        Also stream the recording to a viewer of its own.
    """

    path: Path | None = None
    spawn: bool = False

    @property
    def enabled(self) -> bool:
        """A recording is asked for (a path, a viewer or both)."""
        return self.path is not None or self.spawn

    def target(self, *, scenario: str | None = None, load_kg: float | None = None,
               controller: str | None = None) -> Path | None:
        """File for one run: ``path`` itself if it is a ``.rrd``, else a file in the folder."""
        if self.path is None:
            return None
        if self.path.suffix == ".rrd":
            return self.path
        if scenario is None or load_kg is None or controller is None:
            raise ConfigError(f"the recordings' folder {str(self.path)!r} names a file by the "
                              f"run's scenario, load and controller; give all three")
        return recording_path(self.path, scenario, load_kg, controller)

    def log(self, record: RunRecord, *, plant=None, scenario: str | None = None,
            load_kg: float | None = None, controller: str | None = None,
            name: str | None = None) -> Path | None:
        """Record one run as asked (nothing if neither flag was given)."""
        if not self.enabled:
            return None
        out = self.target(scenario=scenario, load_kg=load_kg, controller=controller)
        if name is None and scenario is not None:
            name = _default_name({"scenario": scenario, "load_kg": load_kg,
                                  "controller": controller})
        return log_run(record, path=out, spawn=self.spawn, plant=plant, name=name)
