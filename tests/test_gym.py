"""pamsim.gym: the rig as a Gymnasium environment, single and vectorised."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import gymnasium  # the dev extra has it
import numpy as np
import pytest

import pamsim.gym as pg
from pamsim.errors import ConfigError
from pamsim.gym import PAMJointEnv, PAMJointVectorEnv
from pamsim.metrics import summary
from pamsim.paper_data import TABLE2
from pamsim.plant import Plant, PlantParams
from pamsim.sweeps import draw_table2_model
from pamsim.trajectories import scenario

ROOT = Path(__file__).resolve().parent.parent
#: A short episode: one cycle of the 1 Hz sine, 200 periods.
SHORT = {"scenario": "sine-1.0hz", "cycles": 1}


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_make_by_module_path_needs_no_import_and_pamsim_does_not_load_gymnasium():
    out = _run("import sys, gymnasium, pamsim; assert 'pamsim.gym' not in sys.modules; "
               "env = gymnasium.make('pamsim.gym:pamsim/PAMJoint-v0', scenario='sine-0.2hz', "
               "load_kg=2.5, randomize=True, start='rest'); "
               "print(type(env.unwrapped).__name__, env.unwrapped.task.n_steps)")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["PAMJointEnv", "10000"]


def test_without_gymnasium_the_import_says_which_extra_in_one_line():
    out = _run("import sys; sys.modules['gymnasium'] = None; import pamsim.gym")
    last = out.stderr.strip().splitlines()[-1]
    assert out.returncode == 1
    assert last == ("ImportError: pamsim.gym needs Gymnasium 1.x, the 'gym' extra: "
                    "pip install 'pamsim[gym]'")


def test_register_envs_convention_and_the_vector_entry_point():
    gymnasium.register_envs(pg)
    spec = gymnasium.spec(pg.ENV_ID)
    assert spec.vector_entry_point == "pamsim.gym.vector:PAMJointVectorEnv"
    env = gymnasium.make_vec(pg.ENV_ID, num_envs=64)
    assert isinstance(env, PAMJointVectorEnv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (64, 2 * pg.WINDOW + 2) and env.observation_space.contains(obs)
    obs, reward, term, trunc, _ = env.step(np.zeros((64, 1), dtype=np.float32))
    assert reward.shape == term.shape == trunc.shape == (64,)
    assert env.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    check_env(PAMJointEnv(**SHORT), skip_render_check=True)


def test_the_spaces_are_the_daq_angle_the_commands_and_the_reference_window():
    env = PAMJointEnv(**SHORT)
    obs, info = env.reset(seed=3)
    w = pg.WINDOW
    assert env.action_space.low[0] == pytest.approx(-0.7) and env.action_space.high[0] == \
        pytest.approx(0.7)
    assert obs.shape == (2 * w + 2,) and obs.dtype == np.float32
    assert obs[0] == pytest.approx(0.0, abs=0.1)  # at rest, the noisy angle
    assert np.all(obs[1:w + 1] == 0.0)  # no command yet: both muscles at P0
    np.testing.assert_allclose(obs[w + 1:], env.task.ref[:w + 1], rtol=1e-6, atol=1e-5)
    obs, *_ = env.step(np.array([0.25], dtype=np.float32))
    assert obs[1] == np.float32(0.25) and np.all(obs[2:w + 1] == 0.0)
    np.testing.assert_allclose(obs[w + 1:], env.task.ref[1:w + 2], rtol=1e-6, atol=1e-5)
    q = (obs[0] * 340.0 / 5.0) / (20.0 / 2 ** 16)  # the ADC's codes: y is quantised
    assert q == pytest.approx(round(q), abs=1e-3)


def _replay(env, actions, seed):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, step_info = env.step(np.array([a], dtype=np.float32))
        out.append(obs)
    return np.array(out), info, step_info


def test_reset_with_a_seed_is_reproducible_and_seeds_differ():
    env = PAMJointEnv(**SHORT)
    actions = 0.3 * np.sin(np.arange(60) * 0.1)
    a, info_a, _ = _replay(env, actions, 7)
    b, info_b, _ = _replay(env, actions, 7)
    c, info_c, _ = _replay(env, actions, 8)
    assert np.array_equal(a, b) and info_a == info_b
    assert info_c["noise_seed"] != info_a["noise_seed"] and not np.array_equal(a, c)


def test_actions_are_clipped_as_the_valves_clip_and_nan_ends_the_episode():
    env = PAMJointEnv(**SHORT)
    wide, _, _ = _replay(env, [5.0] * 40, 1)
    edge, _, _ = _replay(env, [0.7] * 40, 1)
    assert np.array_equal(wide, edge)  # P_A = 0, P_P = 0.9 MPa either way
    env.reset(seed=1)
    env.step(np.array([0.1], dtype=np.float32))
    with pytest.raises(pg.ActionError, match=r"action dP = nan MPa at period 1 .*call reset"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ConfigError, match="call reset"):
        env.step(np.array([0.1], dtype=np.float32))
    env.reset(seed=1)  # and a reset starts again
    env.step(np.array([0.1], dtype=np.float32))


def test_start_is_rest_and_anything_else_is_refused_by_name():
    assert PAMJointEnv(start="rest", **SHORT).task.start == "rest"
    with pytest.raises(ConfigError, match=r"start='preroll' is not a start .*'rest'"):
        PAMJointEnv(start="preroll", **SHORT)
    with pytest.raises(ConfigError, match="unknown scenario"):
        PAMJointEnv(scenario="sine-7hz")


def test_episode_is_the_cycles_and_info_scores_it_as_the_report_does():
    from controllers import PAPER_TS
    from pamsim.loop import SimIO, run_loop
    from pamsim.metrics import of_record

    env = PAMJointEnv(**SHORT)
    n = env.task.n_steps
    assert n == 200
    actions = (0.4 * np.sin(2 * np.pi * np.arange(n) / n - 0.5)).astype(np.float32)
    env.reset(seed=11)
    rewards, ends = [], []
    for a in actions:
        _, r, term, trunc, info = env.step(np.array([a]))
        rewards.append(r)
        ends.append(term or trunc)
    assert ends == [False] * (n - 1) + [True] and set(info) == set(pg.METRIC_KEYS)

    class Replay:  # the same commands as a controller, on the plant with the same noise
        preview, ts, last = 0, PAPER_TS, None

        def __init__(self):
            self.k = 0

        def reset(self):
            self.k = 0

        def step(self, y, r):
            self.k += 1
            return float(actions[self.k - 1])

    plant = Plant(seed=env.reset(seed=11)[1]["noise_seed"])
    rec = run_loop(Replay(), SimIO(plant), scenario(env.task.scenario), n)
    assert info == of_record(rec)  # the report's scoring, to the last bit
    # the return is -n (RMSTE^2 + weight x chattering), with the report's figures
    expected = -n * (info["rmste_deg"] ** 2 + pg.CHATTER_WEIGHT * info["chatter_mpa_s"])
    assert sum(rewards) == pytest.approx(expected, rel=1e-9)
    assert summary(rec["ref_deg"], rec["y_deg"], rec["u_mpa"], PAPER_TS) == info


def test_the_default_plant_is_the_documented_one_and_randomize_draws_table2():
    env = PAMJointEnv(**SHORT)
    for seed in range(3):
        env.reset(seed=seed)
        assert env.plant.params == PlantParams()
    rnd = PAMJointEnv(randomize=True, **SHORT)
    base = PlantParams()
    drawn = []
    for seed in range(6):
        _, info = rnd.reset(seed=seed)
        rng = np.random.default_rng(seed)  # the episode's generator, as Gymnasium seeds it
        model, _ = draw_table2_model(rng, mode=pg.RANDOMIZATION_MODE)
        delay = base.transport_delay_s + (model["d"] - TABLE2["mean"]["d"]) * 0.005
        mass = base.link_mass_kg * (TABLE2["mean"]["b1"] + TABLE2["mean"]["b2"]) / (
            model["b1"] + model["b2"])
        assert info["transport_delay_s"] == pytest.approx(delay, abs=1e-12)
        assert info["link_mass_kg"] == pytest.approx(mass, rel=1e-12)
        assert rnd.plant.params == dataclasses.replace(
            base, transport_delay_s=info["transport_delay_s"], link_mass_kg=info["link_mass_kg"])
        drawn.append(info["transport_delay_s"])
    assert len(set(drawn)) > 1


def _compare(vec, sync, steps: int, n: int, rng) -> int:
    """Step both with the same actions; the number of episode ends seen."""
    ends = 0
    for t in range(steps):
        a = (0.3 * np.sin(0.05 * t) + 0.1 * rng.standard_normal((n, 1))).astype(np.float32)
        rv, rs = vec.step(a), sync.step(a)
        for x, y in zip(rv[:4], rs[:4], strict=True):
            assert np.array_equal(x, y), t
        assert rv[4].keys() == rs[4].keys()
        for key in rv[4]:
            assert np.array_equal(rv[4][key], rs[4][key]), (t, key)
        ends += int(rv[3].any())
    return ends


@pytest.mark.parametrize("randomize", [False, True])
def test_the_vectorised_env_equals_single_envs_across_an_autoreset(randomize):
    n, kw = 3, {**SHORT, "randomize": randomize}
    vec = gymnasium.make_vec(pg.ENV_ID, num_envs=n, **kw)
    sync = gymnasium.make_vec(pg.ENV_ID, num_envs=n, vectorization_mode="sync", **kw)
    ov, iv = vec.reset(seed=5)
    os_, is_ = sync.reset(seed=5)
    assert np.array_equal(ov, os_) and iv.keys() == is_.keys()
    assert all(np.array_equal(iv[k], is_[k]) for k in iv)
    assert _compare(vec, sync, 215, n, np.random.default_rng(0)) == 1  # 200 periods, reset
    assert _compare(vec, sync, 186, n, np.random.default_rng(1)) == 1  # the second ends
    assert np.array_equal(vec.reset(seed=6)[0], sync.reset(seed=6)[0])  # a reset after it
    assert _compare(vec, sync, 20, n, np.random.default_rng(2)) == 0  # steps, not resets


def test_the_vectorised_env_names_the_sub_env_of_a_nan_action():
    vec = PAMJointVectorEnv(4, **SHORT)
    vec.reset(seed=0)
    a = np.zeros((4, 1), dtype=np.float32)
    a[2] = np.nan
    with pytest.raises(pg.ActionError, match=r"sub-environment 2: action dP = nan"):
        vec.step(a)
    with pytest.raises(ConfigError, match="call reset"):
        vec.step(np.zeros((4, 1), dtype=np.float32))


def test_the_vectorised_env_gives_the_same_rigs_on_two_threads():
    one, two = PAMJointVectorEnv(4, **SHORT), PAMJointVectorEnv(4, nthread=2, **SHORT)
    a, b = one.reset(seed=2)[0], two.reset(seed=2)[0]
    for t in range(30):
        u = np.full((4, 1), 0.02 * t, dtype=np.float32)
        a, b = one.step(u)[0], two.step(u)[0]
    assert np.array_equal(a, b) and np.ptp(a[:, 0]) > 0  # the noise differs per rig


def _baseline():
    import importlib.util

    spec = importlib.util.spec_from_file_location("gym_es", ROOT / "examples" / "gym_es.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_es_baseline_improves_over_its_untrained_start():
    es = _baseline()
    w, curve = es.train(generations=6, population=8, **SHORT, seed=1)
    env = PAMJointVectorEnv(1, **SHORT)
    zero, _ = es.episode_returns(env, np.zeros((1, w.size)), 50)
    trained, final = es.episode_returns(env, w[None, :], 50)
    assert curve[0]["reward_per_step"] == pytest.approx(zero[0], rel=0.05)  # dP = 0
    assert trained[0] > 0.8 * zero[0] and curve[-1]["reward_per_step"] > curve[0][
        "reward_per_step"]
    assert final["rmste_deg"][0] < curve[0]["rmste_deg"]


def test_a_trained_policy_runs_through_the_python_controller_path(tmp_path):
    from controllers import PAPER_MODEL
    from pamsim import TrackSpec, track

    es = _baseline()
    rng = np.random.default_rng(4)
    w = 0.2 * rng.standard_normal(es.N_FEATURES)
    w[0] = 2.0  # some feedback on the error: a policy that tracks, roughly
    path = tmp_path / "policy.npz"
    np.savez(path, weights=w, scenario=SHORT["scenario"])
    env = PAMJointVectorEnv(1, **SHORT)
    noise_seed = int(env.reset(seed=9)[1]["noise_seed"][0])
    _, final = es.episode_returns(env, w[None, :], 9)
    res = track(TrackSpec(SHORT["scenario"], f"python:{ROOT / 'examples' / 'gym_es.py'}:Trained",
                          cycles=1, gains={"policy": str(path)}, model=PAPER_MODEL,
                          seed=noise_seed))
    # the same observations, so the same commands and the report's figures to the bit
    for key in ("rmste_deg", "mte_deg", "chatter_mpa_s"):
        assert res.document[key] == final[key][0], key


@pytest.mark.parametrize("name", pg.__all__)
def test_the_public_names_are_documented_like_numpydoc(name):
    import inspect

    from test_public_api import _constant_documented, problems

    obj = getattr(pg, name)
    if inspect.isfunction(obj) or inspect.isclass(obj):
        assert problems(obj) == []
    else:
        assert _constant_documented(pg, name), f"{name}: no #: comment where defined"


def test_the_bench_measures_both_ratios_and_judges_them():
    from pamsim.benchmarks import bench_gym

    from pamsim.studies import bench

    keys = {"gym_vector_speedup", "gym_vector_vs_mujoco"}
    assert keys <= set(bench.JSON_KEYS) and keys <= set(bench.TARGETS)
    r = bench_gym.measure(num_envs=4, steps=5, repeat=1)
    assert r["gym_vector_speedup"] > 0 and r["gym_vector_vs_mujoco"] > 0
    assert r["gym_vector_speedup"] == pytest.approx(
        r["sync_step_us_per_env"] / r["vector_step_us_per_rig"])
    rows = bench._gym_rows({"gym_vector_speedup": 2.7, "gym_vector_vs_mujoco": 1.2})
    assert [row[3] for row in rows] == ["missed", "met"]
    assert bench._gym_rows({"gym_vector_speedup": None}) == []


def test_without_the_c_stepper_a_python_loop_steps_the_same_rigs(monkeypatch):
    import pamsim.gym.stepper as stepper

    c_env = PAMJointVectorEnv(3, **SHORT)
    a = c_env.reset(seed=4)[0]
    monkeypatch.setattr(stepper, "stepper", lambda: None)
    py_env = PAMJointVectorEnv(3, **SHORT)
    b = py_env.reset(seed=4)[0]
    for t in range(25):
        u = np.full((3, 1), 0.3 * np.sin(0.2 * t), dtype=np.float32)
        monkeypatch.undo()
        a = c_env.step(u)[0]
        monkeypatch.setattr(stepper, "stepper", lambda: None)
        b = py_env.step(u)[0]
    assert np.array_equal(a, b)
