"""Rerun recordings: saved files verify, read back with the right paths, samples and values.

The 3D part runs on a small MJCF of the tests' own (the code is generic on names)
and on the MuJoCo plant. rerun's analytics are off for every process the tests
start (tests/conftest.py); no test opens a viewer.
"""

from __future__ import annotations

import argparse
import math
import subprocess

import mujoco
import numpy as np
import pytest
import rerun as rr

from controllers import DFISMC, PAPER_MODEL
from pamsim import recording as R
from pamsim.cli import main as cli_main
from pamsim.cli.common import add_rerun_args, rerun_options
from pamsim.errors import ConfigError
from pamsim.loop import CORE_COLUMNS, RunRecord, SimIO, run_loop
from pamsim.plant import LinearPlant
from pamsim.pressure import P_MAX_MPA
from pamsim.trajectories import sine

TS = 0.005  # control period [s] of the synthetic runs (the paper's 5 ms)

# A rig of our own, generic on names: a hinge with a drum, a link with a load,
# two spatial tendons wrapping the drum from fixed anchors.
TINY_MJCF = """
<mujoco model="tiny_rig">
  <worldbody>
    <site name="a_anchor" pos="-0.05 0 0.3" size="0.004"/>
    <site name="p_anchor" pos="0.05 0 0.3" size="0.004"/>
    <body name="drum_body">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="drum" type="cylinder" size="0.02 0.01" zaxis="0 1 0" rgba="0.6 0.6 0.6 1"/>
      <site name="a_end" pos="0.02 0 -0.005" size="0.003"/>
      <site name="p_end" pos="-0.02 0 -0.005" size="0.003"/>
      <body name="arm" pos="0 0 -0.02">
        <geom name="bar" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.008"/>
        <geom name="weight" type="box" pos="0 0 -0.2" size="0.02 0.02 0.02"/>
        <geom name="hidden" type="sphere" size="0.5" group="3"/>
        <site name="load" pos="0 0 -0.2" size="0.01"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="anterior" width="0.003">
      <site site="a_anchor"/><geom geom="drum"/><site site="a_end"/>
    </spatial>
    <spatial name="posterior" width="0.003">
      <site site="p_anchor"/><geom geom="drum"/><site site="p_end"/>
    </spatial>
  </tendon>
</mujoco>
"""

EXTRA = ("theta_deg", "omega_deg_s", "p_a_mpa", "p_p_mpa", "f_a_n", "f_p_n", "l_a_m", "l_p_m")


@pytest.fixture(autouse=True)
def _strict():
    """Misuse of the rerun API raises instead of warning."""
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


def synthetic_record(n: int = 400, extra: bool = True) -> RunRecord:
    """A run with known, distinct values in every column."""
    k = np.arange(n)
    t = k * TS
    cols = {c: np.zeros(n) for c in CORE_COLUMNS}
    cols["t_s"] = t
    cols["ref_deg"] = 20.0 * np.sin(2 * np.pi * t)
    cols["y_deg"] = 18.0 * np.sin(2 * np.pi * t - 0.3)
    cols["u_mpa"] = 0.3 * np.cos(2 * np.pi * t)
    cols["p_a_cmd_mpa"] = np.clip(0.2 - cols["u_mpa"], 0, None)
    cols["p_p_cmd_mpa"] = 0.2 + cols["u_mpa"]
    cols["e_k_deg"] = cols["ref_deg"] - cols["y_deg"] + 0.01
    cols["s_k_deg"] = 0.5 * np.sin(t)
    cols["p_hat_deg"] = 0.1 * k / n
    if extra:
        cols["theta_deg"] = cols["y_deg"] - 0.05
        cols["omega_deg_s"] = np.gradient(cols["theta_deg"], TS)
        cols["p_a_mpa"] = 0.9 * cols["p_a_cmd_mpa"]
        cols["p_p_mpa"] = 0.9 * cols["p_p_cmd_mpa"]
        cols["f_a_n"] = 300.0 * cols["p_a_mpa"]
        cols["f_p_n"] = 310.0 * cols["p_p_mpa"]
        cols["l_a_m"] = 0.38 + 1e-4 * cols["theta_deg"]
        cols["l_p_m"] = 0.38 - 1e-4 * cols["theta_deg"]
    meta = {"ts": TS, "reference": "sine-1hz", "scenario": "sine-1hz", "load_kg": 2.5,
            "controller": "dfismc", "preview": 22}
    return RunRecord(cols, meta)


@pytest.fixture(scope="module")
def tiny_model():
    return mujoco.MjModel.from_xml_string(TINY_MJCF)


@pytest.fixture(scope="module")
def saved(tmp_path_factory, tiny_model):
    """One recording with series and scene, saved once for the read-back tests."""
    rr.set_strict_mode(True)
    record = synthetic_record()
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    out = R.log_run(record, path=path, plant=tiny_model, recording_id="test-run",
                    scene_stride=1)
    assert out == path
    return path, record


def chunks(path):
    return list(rr.chunk.RrdReader(path).stream())


def time_rows(path, entity: str):
    """(times [s], record batch columns) of the temporal rows of one entity."""
    t, cols = [], {}
    for ch in chunks(path):
        if ch.entity_path != "/" + entity or ch.is_static:
            continue
        batch = ch.to_record_batch()
        t.append(batch.column(R.TIMELINE).cast("int64").to_numpy() * 1e-9)
        for name in batch.schema.names:
            if name == R.TIMELINE:
                continue
            cols.setdefault(name, []).extend(batch.column(name).to_pylist())
    return np.concatenate(t), cols


def static_components(path, entity: str) -> dict:
    out = {}
    for ch in chunks(path):
        if ch.entity_path == "/" + entity and ch.is_static:
            out.update(ch.to_record_batch().to_pydict())
    return out


# ----------------------------------------------------------------------- the file


def test_saved_recording_passes_rrd_verify(saved):
    path, _ = saved
    proc = subprocess.run([str(R.rerun_executable()), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "without error" in proc.stdout + proc.stderr


def test_rrd_verify_rejects_a_truncated_file(saved, tmp_path):
    """The verify check above can fail: a file cut in the middle does not pass."""
    path, _ = saved
    bad = tmp_path / "cut.rrd"
    data = path.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    proc = subprocess.run([str(R.rerun_executable()), "rrd", "verify", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0


def test_file_holds_one_recording_and_the_blueprint(saved):
    path, _ = saved
    reader = rr.chunk.RrdReader(path)
    recs = reader.recordings()
    assert [(r.application_id, r.recording_id) for r in recs] == [(R.APPLICATION_ID,
                                                                    "test-run")]
    assert len(reader.blueprints()) == 1
    name = static_components(path, "__properties")
    assert name["RecordingInfo:name"] == [["sine-1hz / 2.5 kg / dfismc"]]


# ----------------------------------------------------------------------- series


def test_read_back_series_paths_samples_and_values(saved):
    path, record = saved
    series = R.read_columns(path)
    expected = {s.path for s in R.SERIES}
    assert set(series) == expected
    n = len(record)
    for spec in R.SERIES:
        t, v = series[spec.path]
        assert t.size == n, spec.path
        np.testing.assert_allclose(t, np.arange(n) * TS, atol=1e-9)
    # values at a few chosen times: t = 0, 0.5 s, 1.235 s and the last sample
    for k in (0, 100, 247, n - 1):
        assert series["joint/angle/reference"][1][k] == pytest.approx(record["ref_deg"][k])
        assert series["joint/angle/measured"][1][k] == pytest.approx(record["y_deg"][k])
        assert series["joint/error"][1][k] == pytest.approx(
            record["ref_deg"][k] - record["y_deg"][k])
        assert series["ctrl/u"][1][k] == pytest.approx(record["u_mpa"][k])
        assert series["ctrl/surface"][1][k] == pytest.approx(record["s_k_deg"][k])
        assert series["ctrl/p_hat"][1][k] == pytest.approx(record["p_hat_deg"][k])
        assert series["pam/anterior/pressure/cmd"][1][k] == pytest.approx(
            record["p_a_cmd_mpa"][k])
        assert series["pam/posterior/pressure/actual"][1][k] == pytest.approx(
            record["p_p_mpa"][k])
        assert series["pam/anterior/force"][1][k] == pytest.approx(record["f_a_n"][k])
        assert series["pam/posterior/force"][1][k] == pytest.approx(record["f_p_n"][k])


def test_styling_is_static_and_logged_once(saved):
    path, _ = saved
    for spec in R.SERIES:
        styles = [ch for ch in chunks(path)
                  if ch.entity_path == "/" + spec.path and ch.is_static]
        assert len(styles) == 1 and styles[0].num_rows == 1, spec.path
        comp = styles[0].to_record_batch().to_pydict()
        assert comp["SeriesLines:names"] == [[spec.name]]
        r, g, b = spec.color
        assert comp["SeriesLines:colors"] == [[(r << 24) | (g << 16) | (b << 8) | 0xFF]]


def test_series_are_sent_as_columns_not_rows(saved):
    """One chunk holds many rows: the run went out with send_columns."""
    path, record = saved
    ref = [ch for ch in chunks(path)
           if ch.entity_path == "/joint/angle/reference" and not ch.is_static]
    assert sum(ch.num_rows for ch in ref) == len(record)
    assert len(ref) <= 2


def test_rig_record_without_plant_extras_and_nan_internals(tmp_path):
    """On the rig (no plant state) and without controller internals those series are absent."""
    record = synthetic_record(50, extra=False)
    record.columns["s_k_deg"][:] = math.nan
    record.columns["p_hat_deg"][:] = math.nan
    path = R.log_run(record, path=tmp_path / "sub" / "rig.rrd")
    series = R.read_columns(path)
    assert "ctrl/surface" not in series and "ctrl/p_hat" not in series
    assert "pam/anterior/pressure/actual" not in series and "joint/angle/true" not in series
    assert {"joint/angle/reference", "joint/angle/measured", "joint/error", "ctrl/u",
            "pam/anterior/pressure/cmd", "pam/posterior/pressure/cmd"} <= set(series)
    assert not any(ch.entity_path.startswith("/scene") for ch in chunks(path))


def test_closed_loop_run_on_linear_plant_round_trips(tmp_path):
    """A real run_loop record; the linear plant has no MuJoCo model, so no scene."""
    plant = LinearPlant(PAPER_MODEL)
    ctrl = DFISMC(PAPER_MODEL)
    n = 400
    record = run_loop(ctrl, SimIO(plant), sine(1.0), n, meta={"scenario": "sine-1.0hz"})
    path = R.log_run(record, path=tmp_path / "lin.rrd", plant=plant)
    series = R.read_columns(path, ["joint/angle/measured", "ctrl/surface", "joint/angle/true"])
    assert set(series) == {"joint/angle/measured", "ctrl/surface", "joint/angle/true"}
    np.testing.assert_allclose(series["joint/angle/measured"][1], record["y_deg"])
    np.testing.assert_allclose(series["ctrl/surface"][1], record["s_k_deg"])
    np.testing.assert_allclose(series["joint/angle/true"][1], record["theta_deg"])
    assert not any(ch.entity_path.startswith("/scene") for ch in chunks(path))


# ----------------------------------------------------------------------- scene


def _quat_angle_about_y(xyzw) -> float:
    x, y, z, w = xyzw
    assert abs(x) < 1e-6 and abs(z) < 1e-6
    return math.degrees(2.0 * math.atan2(y, w))


def test_scene_static_geometry(saved, tiny_model):
    path, _ = saved
    drum = static_components(path, "scene/drum_body/drum")
    assert drum["Cylinders3D:radii"] == [[pytest.approx(0.02)]]
    assert drum["Cylinders3D:lengths"] == [[pytest.approx(0.02)]]
    bar = static_components(path, "scene/drum_body/arm/bar")
    assert bar["Capsules3D:lengths"] == [[pytest.approx(0.2)]]
    assert static_components(path, "scene/drum_body/arm/weight")["Boxes3D:half_sizes"] == [
        [[pytest.approx(0.02)] * 3]]
    assert "Ellipsoids3D:half_sizes" in static_components(path, "scene/drum_body/arm/load")
    # the tendon end points are drawn, the collision-group geom is not
    assert "Ellipsoids3D:half_sizes" in static_components(path, "scene/a_anchor")
    assert "Ellipsoids3D:half_sizes" in static_components(path, "scene/drum_body/p_end")
    paths = {ch.entity_path for ch in chunks(path)}
    assert not any(p.endswith("/hidden") for p in paths)
    assert static_components(path, "scene")["ViewCoordinates:xyz"]
    # the arm does not move relative to the drum: one static pose, no time series
    arm = static_components(path, "scene/drum_body/arm")
    assert arm["Transform3D:translation"] == [[pytest.approx([0.0, 0.0, -0.02])]]
    assert not any(ch.entity_path == "/scene/drum_body/arm" and not ch.is_static
                   for ch in chunks(path))


def _rotate(q_xyzw, v):
    x, y, z, w = q_xyzw
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _compose(path, entity: str, k: int):
    """World pose (t, q xyzw) of an entity at row k from the logged transform chain."""
    parts = entity.split("/")
    t_w, q_w = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    for i in range(2, len(parts) + 1):
        ent = "/".join(parts[:i])
        static = static_components(path, ent)
        if "Transform3D:translation" in static:
            t, q = static["Transform3D:translation"][0][0], static["Transform3D:quaternion"][0][0]
        else:
            _, cols = time_rows(path, ent)
            t, q = cols["Transform3D:translation"][k][0], cols["Transform3D:quaternion"][k][0]
        t_w = t_w + _rotate(q_w, np.array(t))
        x1, y1, z1, w1 = q_w
        x2, y2, z2, w2 = q
        q_w = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    return t_w, q_w


def test_scene_pose_follows_the_true_angle(saved, tiny_model):
    """Only the jointed body has a time series; composed poses match MuJoCo's."""
    path, record = saved
    t, cols = time_rows(path, "scene/drum_body")
    assert t.size == len(record)
    data = mujoco.MjData(tiny_model)
    for k in (0, 77, 250, len(record) - 1):
        got = _quat_angle_about_y(cols["Transform3D:quaternion"][k][0])
        assert got == pytest.approx(record["theta_deg"][k], abs=1e-4)
        data.qpos[0] = math.radians(record["theta_deg"][k])
        mujoco.mj_kinematics(tiny_model, data)
        t_w, _ = _compose(path, "scene/drum_body/arm/weight", k)
        np.testing.assert_allclose(t_w, data.geom("weight").xpos, atol=1e-6)


def test_scene_tendon_paths_and_pressure_colours(saved, tiny_model):
    path, record = saved
    t, cols = time_rows(path, "scene/muscle/anterior")
    assert t.size == len(record)
    data = mujoco.MjData(tiny_model)
    for k in (0, 120, 333):
        strips = cols["LineStrips3D:strips"][k]
        assert len(strips) == 1
        pts = np.array(strips[0])
        # ends: the fixed anchor and the attachment site turned by theta
        data.qpos[0] = math.radians(record["theta_deg"][k])
        mujoco.mj_kinematics(tiny_model, data)
        np.testing.assert_allclose(pts[0], [-0.05, 0.0, 0.3], atol=1e-6)
        np.testing.assert_allclose(pts[-1], data.site("a_end").xpos, atol=1e-6)
        rgb = R.pressure_colors(record["p_a_mpa"][k])[0]
        (c,) = cols["LineStrips3D:colors"][k]
        assert [(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255] == list(rgb)


def test_scene_stride_decimates_only_the_moving_parts(tmp_path, tiny_model):
    record = synthetic_record(101)
    path = R.log_run(record, path=tmp_path / "s.rrd", plant=tiny_model, scene_stride=10)
    t, _ = time_rows(path, "scene/drum_body")
    np.testing.assert_allclose(t, np.arange(0, 101, 10) * TS, atol=1e-9)
    assert R.read_columns(path)["joint/angle/measured"][0].size == 101


def test_scene_defaults_to_50_hz_and_series_keep_every_period(tmp_path, tiny_model):
    record = synthetic_record(50)  # ts = 5 ms: every 4th period
    path = R.log_run(record, path=tmp_path / "d.rrd", plant=tiny_model)
    t, _ = time_rows(path, "scene/drum_body")
    np.testing.assert_allclose(t, np.arange(0, 50, 4) * TS, atol=1e-9)
    t_m, _ = time_rows(path, "scene/muscle/posterior")
    np.testing.assert_allclose(t_m, t)
    assert R.read_columns(path)["joint/angle/measured"][0].size == 50
    assert R.scene_stride_for(0.001) == 20


def test_pressure_colors_scale():
    c = R.pressure_colors([0.0, P_MAX_MPA / 2, P_MAX_MPA, 2.0, math.nan])
    assert c.dtype == np.uint8 and c.shape == (5, 3)
    assert list(c[0]) == [70, 110, 200] and list(c[2]) == [235, 50, 40]
    assert list(c[3]) == list(c[2])  # clipped at the ceiling
    assert list(c[4]) == [128, 128, 128]
    assert c[0, 0] < c[1, 0] < c[2, 0]


def test_unknown_joint_falls_back_to_the_only_hinge(tmp_path, tiny_model):
    rec = rr.RecordingStream(R.APPLICATION_ID, recording_id="j")
    rec.save(tmp_path / "j.rrd")
    R.log_scene(tiny_model, synthetic_record(5), rec, joint="no-such-joint")
    two = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='a'/><geom size='.1'/><body>"
        "<joint name='b'/><geom size='.1'/></body></body></worldbody></mujoco>")
    with pytest.raises(ConfigError, match="no-such-joint"):
        R.log_scene(two, synthetic_record(5), rec, joint="no-such-joint")


# ----------------------------------------------------------------------- API and CLI


def test_log_run_argument_errors(tmp_path):
    record = synthetic_record(5)
    with pytest.raises(ConfigError, match="path"):
        R.log_run(record)
    rec = rr.RecordingStream(R.APPLICATION_ID, recording_id="x")
    with pytest.raises(ConfigError, match="not both"):
        R.log_run(record, rec=rec, path=tmp_path / "x.rrd")
    with pytest.raises(ConfigError, match="stride"):
        R.log_run(record, path=tmp_path / "y.rrd",
                  plant=mujoco.MjModel.from_xml_string(TINY_MJCF), scene_stride=0)


def test_log_into_a_callers_stream(tmp_path):
    rec = rr.RecordingStream(R.APPLICATION_ID, recording_id="caller")
    out = tmp_path / "caller.rrd"
    rec.save(out)
    assert R.log_run(synthetic_record(20), rec=rec, name="mine") is None
    rec.flush()
    rec.disconnect()
    assert R.read_columns(out)["joint/angle/reference"][0].size == 20
    assert static_components(out, "__properties")["RecordingInfo:name"] == [["mine"]]


def test_recording_path_names_one_file_per_run(tmp_path):
    p = R.recording_path(tmp_path, "gait-2.5s", 2.5, "dfismc-table3")
    assert p == tmp_path / "gait-2.5s_2.5kg_dfismc-table3.rrd"
    assert R.recording_path(tmp_path, "sine 1/2", 0, "a b").name == "sine-1-2_0kg_a-b.rrd"
    with pytest.raises(ConfigError, match="-1"):
        R.recording_path(tmp_path, "x", -1.0, "c")


def test_rerun_flags_are_defined_once_and_parsed(tmp_path):
    p = argparse.ArgumentParser()
    add_rerun_args(p)
    assert rerun_options(p.parse_args([])) == R.RerunOptions()
    assert not rerun_options(p.parse_args([])).enabled
    opts = rerun_options(p.parse_args(["--rerun", str(tmp_path / "a.rrd"), "--rerun-spawn"]))
    assert opts.path == tmp_path / "a.rrd" and opts.spawn and opts.enabled
    assert opts.target() == tmp_path / "a.rrd"
    many = argparse.ArgumentParser()
    add_rerun_args(many, many=True)
    folder = rerun_options(many.parse_args(["--rerun", str(tmp_path / "runs")]))
    assert folder.target(scenario="sine-0.5hz", load_kg=0.0, controller="dsmc") == \
        tmp_path / "runs" / "sine-0.5hz_0kg_dsmc.rrd"
    with pytest.raises(ConfigError, match="folder"):
        folder.target()


def test_options_log_writes_the_folder_file(tmp_path):
    opts = R.RerunOptions(path=tmp_path / "runs")
    out = opts.log(synthetic_record(10), scenario="sine-1.0hz", load_kg=2.5,
                   controller="dsmc")
    assert out == tmp_path / "runs" / "sine-1.0hz_2.5kg_dsmc.rrd" and out.exists()
    assert R.RerunOptions().log(synthetic_record(10)) is None


def test_view_command_prints_the_viewer_call_without_launching(saved, tmp_path, capsys):
    path, _ = saved
    assert cli_main(["view", "--print-command", str(path)]) == 0
    line = capsys.readouterr().out.strip()
    exe, *bind, arg = line.split(" ")
    assert exe == str(R.rerun_executable()) and arg == str(path)
    assert bind == ["--bind", "127.0.0.1"]  # whatever it serves, on the loopback only
    assert R.rerun_executable().exists()
    # a folder opens every recording in it
    assert R.viewer_command([path.parent])[3:] == [str(p) for p in
                                                   sorted(path.parent.glob("*.rrd"))]


def test_view_rejects_missing_files(tmp_path, capsys):
    assert cli_main(["view", str(tmp_path / "missing.rrd")]) == 2
    assert "missing.rrd" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="no .rrd"):
        R.viewer_command([tmp_path])


def test_analytics_are_off_for_rerun_processes(tmp_path):
    """The tests' rerun config disables analytics; the CLI reports it as such."""
    proc = subprocess.run([str(R.rerun_executable()), "analytics", "config"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert '"analytics_enabled": false' in proc.stdout


def test_tendon_paths_split_at_pulleys():
    pts = np.arange(21.0).reshape(7, 3)
    obj = np.array([-1, 0, 0, -2, -1, -1, -1])
    strips = R.scene._split_at_pulleys(pts, obj)
    assert [s.tolist() for s in strips] == [pts[:3].tolist(), pts[4:].tolist()]
    assert R.scene._split_at_pulleys(pts[:1], obj[:1]) == []


def test_fixed_length_tendon_paths_take_the_array_path():
    """Same point count at every step: one (steps, points, 3) array, one strip a row."""
    wx = np.random.default_rng(0).normal(size=(5, 8, 3))
    wobj = np.full((5, 8), -1)
    cols = R.scene._strip_columns(wx, wobj, np.full(5, 4), np.full(5, 4))
    (strips,) = list(cols)
    arrow = strips.as_arrow_array()
    assert len(arrow) == 5
    np.testing.assert_allclose(np.array(arrow[2].as_py()[0]), wx[2, 4:8], rtol=1e-6)


def test_view_png_renders_the_series_without_a_viewer(saved, tmp_path, capsys):
    path, _ = saved
    out = tmp_path / "fig" / "run.png"
    assert cli_main(["view", str(path), "--png", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert capsys.readouterr().out.strip() == str(out)


# ----------------------------------------------------------------------- the real plant


@pytest.fixture(scope="module")
def plant_run(tmp_path_factory):
    """A short closed loop on the MuJoCo plant (pamsim.plant) with a 2.5 kg load."""
    from pamsim.plant import Plant

    rr.set_strict_mode(True)
    plant = Plant(load_kg=2.5, seed=1)
    record = run_loop(DFISMC(PAPER_MODEL), SimIO(plant), sine(1.0), 120,
                      meta={"scenario": "sine-1.0hz", "load_kg": 2.5, "controller": "dfismc"})
    path = R.log_run(record, path=tmp_path_factory.mktemp("plant") / "plant.rrd", plant=plant,
                     scene_stride=1)
    return path, record, plant


def test_plant_recording_has_every_series_and_the_rig(plant_run):
    path, record, plant = plant_run
    proc = subprocess.run([str(R.rerun_executable()), "rrd", "verify", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    series = R.read_columns(path)
    assert set(series) == {s.path for s in R.SERIES}
    for k in (0, 60, 119):
        assert series["joint/angle/true"][1][k] == pytest.approx(record["theta_deg"][k])
        assert series["pam/posterior/pressure/actual"][1][k] == pytest.approx(
            record["p_p_mpa"][k])
        assert series["pam/anterior/force"][1][k] == pytest.approx(record["f_a_n"][k])
    paths = {ch.entity_path for ch in chunks(path)}
    assert {"/scene/base", "/scene/base/pulley", "/scene/base/pulley/link",
            "/scene/base/pulley/link/load_mass", "/scene/muscle/anterior",
            "/scene/muscle/posterior", "/scene/base/pulley/link/load"} <= paths
    assert "/scene/base/pulley/pulley_wrap" not in paths  # collision group 3


def test_plant_scene_matches_mujoco(plant_run):
    """Composed poses and tendon end points of the recording against MuJoCo's own."""
    path, record, plant = plant_run
    model = plant.model
    data = mujoco.MjData(model)
    _, cols = time_rows(path, "scene/muscle/posterior")
    for k in (5, 60, 110):
        data.qpos[0] = math.radians(record["theta_deg"][k])
        mujoco.mj_kinematics(model, data)
        t_w, _ = _compose(path, "scene/base/pulley/link/load", k)
        np.testing.assert_allclose(t_w, data.site("load").xpos, atol=1e-5)
        (strip,) = cols["LineStrips3D:strips"][k]
        np.testing.assert_allclose(strip[0], data.site("posterior_anchor").xpos, atol=1e-5)
        np.testing.assert_allclose(strip[-1], data.site("posterior_attach").xpos, atol=1e-5)
