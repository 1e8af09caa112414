"""The rig in 3D: its MuJoCo geometry logged once, the moving parts over time.

The kinematics of a finished run are replayed on a fresh ``MjData`` from the
record's angle; body poses, tendon paths and pressure colours go to rerun as
columns at :data:`SCENE_RATE_HZ`, static geometry once.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, DataError
from ..loop import RunRecord
from ..pressure import P_MAX_MPA
from ..units import DEG
from .series import column, rerun_module, time_index, times

__all__ = ["SCENE", "SCENE_RATE_HZ", "MUSCLES", "scene_stride_for", "pressure_colors",
           "model_digest", "GEOMETRY_FIELDS",
           "log_scene", "resolve_joint"]

#: Root entity of the 3D scene.
SCENE = "scene"
#: Rate of the 3D scene's moving parts [Hz] unless a stride is given: the time
#: series keep every control period; the viewer shows the rig at 50 frames per
#: second of run time, as smooth as a display shows it, for a quarter of the scene's
#: logging cost at the paper's 200 Hz (at 100 Hz a 10-cycle run cost 20-24 % more
#: than the run itself, over the 20 % budget;
#: benchmarks/bench_recording.py).
SCENE_RATE_HZ = 50.0
#: Muscles, in the order of the record's pressure suffixes: (name, suffix).
MUSCLES = (("anterior", "a"), ("posterior", "p"))

#: Pressure colour scale of the muscles [RGB]: empty (0 MPa) to the ceiling.
_P_COLD = np.array([70, 110, 200], dtype=float)
_P_HOT = np.array([235, 50, 40], dtype=float)




def scene_stride_for(ts: float) -> int:
    """Control periods between two logged scene frames for a period ``ts`` [s].

    >>> scene_stride_for(0.005), scene_stride_for(0.02), scene_stride_for(0.0)
    (4, 1, 1)
    """
    if not (ts > 0 and math.isfinite(ts)):
        return 1
    return max(1, round(1.0 / (SCENE_RATE_HZ * ts)))


def pressure_colors(p_mpa, p_max_mpa: float = P_MAX_MPA) -> np.ndarray:
    """Muscle colour for each pressure: blue when empty to red at ``p_max`` [uint8 RGB].

    NaN pressures come out grey.
    """
    p = np.atleast_1d(np.asarray(p_mpa, dtype=float))
    x = np.clip(p / p_max_mpa, 0.0, 1.0)
    rgb = _P_COLD + x[:, None] * (_P_HOT - _P_COLD)
    rgb[~np.isfinite(p)] = 128.0
    return np.rint(rgb).astype(np.uint8)


def _name(model, objtype, i: int, prefix: str) -> str:
    import mujoco  # heavy: kept off the import path of pamsim

    name = mujoco.mj_id2name(model, objtype, i)
    return name if name else f"{prefix}{i}"


def _xyzw(wxyz) -> np.ndarray:
    """MuJoCo quaternions are (w, x, y, z); rerun's are (x, y, z, w)."""
    q = np.asarray(wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _relative_pose(xp, qp, xb, qb) -> tuple[np.ndarray, np.ndarray]:
    """Pose of frame b in frame p, from both world poses (rows of steps)."""
    qp_inv = qp * np.array([1.0, -1.0, -1.0, -1.0])
    d = np.concatenate([np.zeros(xb.shape[:-1] + (1,)), xb - xp], axis=-1)
    t = _quat_mul(_quat_mul(qp_inv, d), qp)[..., 1:]
    return t, _quat_mul(qp_inv, qb)


def _shape(model, g: int):
    """The rerun archetype drawing geom ``g`` in its own frame, or None (plane, mesh...)."""
    import mujoco  # heavy: kept off the import path of pamsim

    rr = rerun_module()
    gt = mujoco.mjtGeom
    size = model.geom_size[g]
    color = np.rint(np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
    kind = int(model.geom_type[g])
    if kind == gt.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if kind == gt.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color],
                              fill_mode="solid")
    if kind == gt.mjGEOM_CAPSULE:
        # rerun's capsule runs from (0, 0, 0) to (0, 0, length); MuJoCo's is centred
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                             translations=[[0.0, 0.0, -size[1]]], colors=[color])
    if kind == gt.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if kind == gt.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
    return None


def _split_at_pulleys(pts: np.ndarray, obj: np.ndarray) -> list[np.ndarray]:
    """One tendon's wrap points -> its strips, split at pulleys (wrap_obj == -2)."""
    cuts = np.flatnonzero(obj == -2)
    if cuts.size == 0:
        return [pts] if len(pts) >= 2 else []
    pieces = np.split(pts, cuts)
    return [piece[1:] if i else piece for i, piece in enumerate(pieces)
            if len(piece) - (1 if i else 0) >= 2]


def _strips_arrow(points: np.ndarray, lengths: np.ndarray):
    """Arrow array of line strips (rerun's LineStrip3D type) from stacked points.

    Built directly: rerun's own conversion walks the strips in Python.
    """
    import pyarrow as pa  # heavy: kept off the import path of pamsim

    rr = rerun_module()
    dtype = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    flat = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1),
                    type=dtype.value_type.value_type)
    inner = pa.FixedSizeListArray.from_arrays(flat, type=dtype.value_type)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    return pa.ListArray.from_arrays(pa.array(offsets), inner, type=dtype)


def _strip_columns(wx: np.ndarray, wobj: np.ndarray, adr: np.ndarray, num: np.ndarray):
    """LineStrips3D strips column of one tendon, one row per logged step.

    ``wx`` (steps, points, 3) and ``wobj`` (steps, points) are MuJoCo's wrap
    points and objects at each step; ``adr`` and ``num`` that tendon's slice.
    """
    rr = rerun_module()
    a0, n0 = int(adr[0]), int(num[0])
    if (n0 >= 2 and np.all(adr == a0) and np.all(num == n0)
            and not np.any(wobj[:, a0:a0 + n0] == -2)):
        # the common case: one strip of fixed length per step
        pts = wx[:, a0:a0 + n0]
        return rr.LineStrips3D.columns(
            strips=_strips_arrow(pts, np.full(len(pts), n0)))
    per_row = [_split_at_pulleys(wx[i, a:a + m], wobj[i, a:a + m])
               for i, (a, m) in enumerate(zip(adr, num, strict=True))]
    flat = [strip for row in per_row for strip in row]
    if not flat:
        return None
    arrow = _strips_arrow(np.concatenate(flat), np.array([len(x) for x in flat]))
    return rr.LineStrips3D.columns(strips=arrow).partition([len(row) for row in per_row])


def resolve_joint(model, joint: str | None) -> int:
    import mujoco  # heavy: kept off the import path of pamsim

    if joint is not None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if j >= 0:
            return j
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    if len(hinges) == 1:
        return hinges[0]
    raise ConfigError(f"joint {joint!r} not in the model and the model has {len(hinges)} "
                      "hinges instead of exactly one")


@dataclass
class _Replay:
    """Poses and tendon paths of a run replayed at the logged rows."""

    rows: np.ndarray
    xpos: np.ndarray  # (n, nbody, 3)
    xquat: np.ndarray  # (n, nbody, 4)
    wx: np.ndarray  # (n, wrap points, 3)
    wobj: np.ndarray  # (n, wrap points)
    wadr: np.ndarray  # (n, ntendon)
    wnum: np.ndarray  # (n, ntendon)


def _replay(model, angle_rad: np.ndarray, qadr: int, rows: np.ndarray) -> _Replay:
    """Set the hinge to each logged angle and read poses and wrap points back."""
    import mujoco  # heavy: kept off the import path of pamsim

    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    qpos = data.qpos.copy()
    nb, n = model.nbody, rows.size
    # MuJoCo's python bindings shape wrap_xpos (nwrap, 6) and wrap_obj (nwrap, 2);
    # ten_wrapadr/ten_wrapnum count single points, so keep the flat lists
    npts = data.wrap_obj.size
    out = _Replay(rows, np.zeros((n, nb, 3)), np.zeros((n, nb, 4)), np.zeros((n, npts, 3)),
                  np.full((n, npts), -1, dtype=int), np.zeros((n, model.ntendon), dtype=int),
                  np.zeros((n, model.ntendon), dtype=int))
    # wrap objects tell pulleys apart (-2); without pulleys they are never needed
    pulleys = bool(np.any(model.wrap_type == mujoco.mjtWrap.mjWRAP_PULLEY))
    q_rad = np.where(np.isfinite(angle_rad), angle_rad, qpos[qadr])
    # views fetched once: each attribute access of MjData builds a new array
    d_q, d_xpos, d_xquat = data.qpos, data.xpos, data.xquat
    d_wx, d_wobj = data.wrap_xpos.reshape(-1, 3), data.wrap_obj.reshape(-1)
    d_adr, d_num = data.ten_wrapadr, data.ten_wrapnum
    kinematics, tendon = mujoco.mj_kinematics, mujoco.mj_tendon
    d_q[:] = qpos  # kinematics leave qpos alone: only the joint changes below
    for i in range(n):
        d_q[qadr] = q_rad[i]
        kinematics(model, data)
        tendon(model, data)
        out.xpos[i] = d_xpos
        out.xquat[i] = d_xquat
        out.wx[i] = d_wx
        if pulleys:
            out.wobj[i] = d_wobj
        out.wadr[i] = d_adr
        out.wnum[i] = d_num
    return out


def _drawn_sites(model, sites: Iterable[str], tendons: Mapping[str, int]) -> list[int]:
    """The named sites the model has, and the sites on the drawn tendons' paths."""
    import mujoco  # heavy: kept off the import path of pamsim

    site_ids = [s for s in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, nm)
                            for nm in sites) if s >= 0]
    for tid in tendons.values():
        for w in range(model.tendon_adr[tid], model.tendon_adr[tid] + model.tendon_num[tid]):
            if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE:
                sid = int(model.wrap_objid[w])
                if sid not in site_ids:
                    site_ids.append(sid)
    return site_ids


def _body_paths(model) -> list[str]:
    """Entity paths of the bodies, nested like the model's tree: scene/<body>/<child>/..."""
    import mujoco  # heavy: kept off the import path of pamsim

    paths = [SCENE] * model.nbody
    for b in range(1, model.nbody):
        paths[b] = (f"{paths[model.body_parentid[b]]}/"
                    f"{_name(model, mujoco.mjtObj.mjOBJ_BODY, b, 'body')}")
    return paths


def _log_bodies(model, rp: _Replay, rec, index, bpaths, drawn, site_ids) -> list[str]:
    """Each used body's pose relative to its parent: static unless a joint moves it."""
    rr = rerun_module()
    geom_body = model.geom_bodyid
    used = {b for b in range(model.nbody)
            if any(geom_body[g] == b for g in drawn) or
            any(model.site_bodyid[x] == b for x in site_ids)}
    for b in list(used):  # the chain up to the world must carry its poses too
        while b > 0:
            used.add(b)
            b = int(model.body_parentid[b])
    written = []
    for b in sorted(used - {0}):
        par = int(model.body_parentid[b])
        t_rel, q_rel = _relative_pose(rp.xpos[:, par], rp.xquat[:, par], rp.xpos[:, b],
                                      rp.xquat[:, b])
        if np.allclose(t_rel, t_rel[0], atol=1e-12) and np.allclose(q_rel, q_rel[0],
                                                                    atol=1e-12):
            rec.log(bpaths[b], rr.Transform3D(translation=t_rel[0],
                                              quaternion=_xyzw(q_rel[0])), static=True)
        else:
            rec.send_columns(bpaths[b], indexes=index, columns=rr.Transform3D.columns(
                translation=t_rel, quaternion=_xyzw(q_rel)))
        written.append(bpaths[b])
    return written


#: The static geometry of the models seen in this process (:func:`_geometry`), by what
#: it is made of: built once, logged into every recording of a model like it.
_GEOMETRY: dict = {}
#: Most models whose geometry :data:`_GEOMETRY` keeps.
_GEOMETRY_MAX = 16
#: The fields of an MjModel its drawn geometry is made of.
GEOMETRY_FIELDS = ("geom_type", "geom_size", "geom_rgba", "geom_pos", "geom_quat",
                   "geom_bodyid", "site_pos", "site_quat", "site_size", "site_rgba",
                   "site_bodyid", "body_parentid", "names")


def model_digest(model, fields) -> str:
    """Hash of the ``fields`` of an MjModel (arrays, or ``stat.center``-like paths): two
    models with the same digest draw the same."""
    h = hashlib.sha256()
    for name in fields:
        value = model
        for part in name.split("."):
            value = getattr(value, part)
        h.update(name.encode())
        h.update(np.ascontiguousarray(value).tobytes())
    return h.hexdigest()


def _geometry(model, bpaths, drawn, site_ids) -> list[tuple[str, tuple]]:
    """Geoms and sites in their bodies' frames: ``(entity path, archetypes)`` each,
    built once per model and set of drawn geoms and sites."""
    import mujoco  # heavy: kept off the import path of pamsim

    key = (model_digest(model, GEOMETRY_FIELDS), tuple(bpaths), tuple(drawn), tuple(site_ids))
    if key in _GEOMETRY:
        return _GEOMETRY[key]
    rr = rerun_module()
    out = []
    for g in drawn:
        shape = _shape(model, g)
        if shape is None:
            continue
        gpath = (f"{bpaths[model.geom_bodyid[g]]}/"
                 f"{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, 'geom')}")
        out.append((gpath, (rr.Transform3D(translation=model.geom_pos[g],
                                           quaternion=_xyzw(model.geom_quat[g])), shape)))
    for x in site_ids:
        spath = (f"{bpaths[model.site_bodyid[x]]}/"
                 f"{_name(model, mujoco.mjtObj.mjOBJ_SITE, x, 'site')}")
        color = np.rint(np.clip(model.site_rgba[x], 0, 1) * 255).astype(np.uint8)
        out.append((spath, (rr.Transform3D(translation=model.site_pos[x],
                                           quaternion=_xyzw(model.site_quat[x])),
                            rr.Ellipsoids3D(half_sizes=[[model.site_size[x][0]] * 3],
                                            colors=[color], fill_mode="solid"))))
    while len(_GEOMETRY) >= _GEOMETRY_MAX:
        del _GEOMETRY[next(iter(_GEOMETRY))]
    _GEOMETRY[key] = out
    return out


def _log_geometry(model, rec, bpaths, drawn, site_ids) -> list[str]:
    """Geoms and sites in their bodies' frames, once (static)."""
    written = []
    for path, archetypes in _geometry(model, bpaths, drawn, site_ids):
        rec.log(path, *archetypes, static=True)
        written.append(path)
    return written


def _log_tendons(model, record: RunRecord, rp: _Replay, rec, index, tendons, muscles,
                 p_max_mpa: float) -> list[str]:
    """Each muscle's path and its pressure colour over time."""
    rr = rerun_module()
    written = []
    for name, tid in tendons.items():
        path = f"{SCENE}/muscle/{name}"
        cols = _strip_columns(rp.wx, rp.wobj, rp.wadr[:, tid], rp.wnum[:, tid])
        p = column(record, muscles[name])
        colors = pressure_colors(p[rp.rows] if p is not None else np.full(rp.rows.size, np.nan),
                                 p_max_mpa)
        width = float(model.tendon_width[tid]) or 0.002
        rec.log(path, rr.LineStrips3D.from_fields(radii=[width]), static=True)
        if cols is None:
            continue
        # one colour per row is broadcast to all strips of that row
        cols_c = rr.LineStrips3D.columns(colors=colors)
        rec.send_columns(path, indexes=index, columns=[*cols, *cols_c])
        written.append(path)
    return written


def _logged_rows(record: RunRecord, stride: int | None):
    """The record's times [s] and the rows the moving parts are logged at."""
    if stride is None:
        stride = scene_stride_for(record.ts if "ts" in record.meta else 0.0)
    if stride < 1:
        raise ConfigError(f"stride must be >= 1, got {stride!r}")
    t_all = times(record)
    return t_all, np.arange(0, t_all.size, stride)


def _angle_and_muscles(record: RunRecord, angle_column: str | None,
                       muscles: Mapping[str, str] | None):
    """The joint angle column [deg] and each muscle's pressure column, as
    :func:`log_scene` defaults them."""
    if angle_column is None:
        angle_column = "theta_deg" if "theta_deg" in record.columns else "y_deg"
    angle = column(record, angle_column)
    if angle is None:
        raise DataError(f"record has no column {angle_column!r} for the joint angle")
    if muscles is None:
        muscles = {name: (f"p_{sfx}_mpa" if f"p_{sfx}_mpa" in record.columns
                          else f"p_{sfx}_cmd_mpa") for name, sfx in MUSCLES}
    return angle, muscles


def log_scene(model, record: RunRecord, rec, *, joint: str | None = "pulley",
              angle_column: str | None = None, sites: Iterable[str] = ("load",),
              muscles: Mapping[str, str] | None = None, stride: int | None = None,
              p_max_mpa: float = P_MAX_MPA) -> list[str]:
    """Send the rig in 3D: static geometry and still bodies once, then what moves.

    The kinematics are replayed on a fresh ``MjData`` (the plant's own is left
    alone): for each logged step the hinge ``joint`` is set to the record's angle
    (``theta_deg``, the true angle, when the plant logged it, else ``y_deg``; the
    other coordinates stay at the ``home`` keyframe or ``qpos0``), then
    ``mj_kinematics`` and ``mj_tendon`` give the body poses and the tendons' wrap points.

    Parameters
    ----------
    model : mujoco.MjModel
        The rig.
    record : RunRecord
        The run.
    rec : rerun.RecordingStream
        Where to log.
    joint : str or None
        Name of the hinge that the record's angle drives; None (or a name the
        model lacks) picks the model's only hinge.
    angle_column : str or None
        Record column with the joint angle [deg]; default ``theta_deg`` else ``y_deg``.
    sites : iterable of str
        Sites drawn as small spheres (the load's marker) besides the sites on the
        tendons' paths, which are always drawn; names the model lacks are skipped.
    muscles : mapping of str to str
        Tendon name -> pressure column used for its colour. Default: each muscle of
        :data:`MUSCLES` by its actual pressure (``p_a_mpa``) if recorded, else the
        command (``p_a_cmd_mpa``).
    stride : int or None
        Log the moving parts every ``stride`` control periods (1: every period);
        None: as close to :data:`SCENE_RATE_HZ` as whole periods allow.
    p_max_mpa : float
        Pressure of the reddest colour [MPa].

    Returns
    -------
    list of str
        The entity paths written.
    """
    import mujoco  # heavy: kept off the import path of pamsim

    t_all, rows = _logged_rows(record, stride)
    angle, muscles = _angle_and_muscles(record, angle_column, muscles)
    tendons = {name: tid for name in muscles
               if (tid := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name)) >= 0}
    qadr = int(model.jnt_qposadr[resolve_joint(model, joint)])
    rp = _replay(model, angle[rows] * DEG, qadr, rows)

    rec.log(SCENE, rerun_module().ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    index = time_index(t_all[rows])
    drawn = [g for g in range(model.ngeom) if model.geom_group[g] != 3] or [*range(model.ngeom)]
    site_ids = _drawn_sites(model, sites, tendons)
    bpaths = _body_paths(model)
    return [*_log_bodies(model, rp, rec, index, bpaths, drawn, site_ids),
            *_log_geometry(model, rec, bpaths, drawn, site_ids),
            *_log_tendons(model, record, rp, rec, index, tendons, muscles, p_max_mpa)]
