"""A numpy-only baseline on ``pamsim/PAMJoint-v0``: a linear policy trained by evolution
strategies on the vectorised environment, and the trained policy as a pamsim controller.

Train (docs/gym.md gives the budget and the learning curve this makes)::

    python examples/gym_es.py --out policy.npz --plot curve.png

then score it like every law, through the ``python:`` controller path::

    pamsim track --scenario sine-0.5hz --controller python:examples/gym_es.py:Trained \\
        --gain policy=policy.npz

The policy reads a few features of the observation (the error now, the angle, the
reference at seven points of the preview and the mean of the last commands in four
blocks, a constant), forms one weighted sum and clips it to the valves' range: 14
weights. Each
generation draws ``population / 2`` antithetic pairs of perturbations, runs each
perturbed policy for one episode in its own sub-environment (one ``step`` call steps
them all in C), ranks the returns and moves the weights along the rank-weighted
perturbations with Adam (Salimans et al., 2017, "Evolution strategies as a scalable
alternative to reinforcement learning").
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

#: Preview offsets [periods] whose reference the policy reads.
PREVIEW = (0, 8, 16, 20, 22, 24, 32)
#: Blocks of the last commands the policy averages [periods ago].
BLOCKS = ((0, 8), (8, 16), (16, 24), (24, 32))
#: Scales of the features: angles [deg], commands [MPa].
ANGLE_DEG, COMMAND_MPA = 20.0, 0.7
N_FEATURES = 2 + len(PREVIEW) + len(BLOCKS) + 1


def features(obs: np.ndarray) -> np.ndarray:
    """The policy's inputs from observations ``(..., 66)``, with a constant last."""
    from pamsim.gym import WINDOW

    obs = np.asarray(obs, dtype=float)
    y = obs[..., 0]
    cmds = obs[..., 1:WINDOW + 1]
    ref = obs[..., WINDOW + 1:]
    cols = [(ref[..., 0] - y) / ANGLE_DEG, y / ANGLE_DEG]
    cols += [ref[..., j] / ANGLE_DEG for j in PREVIEW]
    cols += [cmds[..., a:b].mean(axis=-1) / COMMAND_MPA for a, b in BLOCKS]
    cols.append(np.ones_like(y))
    return np.stack(cols, axis=-1)


def act(weights: np.ndarray, obs: np.ndarray, u_max: float = 0.7) -> np.ndarray:
    """dP [MPa] of the policy ``weights`` (one row per observation, or one for all)."""
    return np.clip(np.sum(features(obs) * weights, axis=-1), -u_max, u_max)


def episode_returns(env, weights: np.ndarray, seed: int) -> tuple[np.ndarray, dict]:
    """One episode of each sub-environment with its row of ``weights``: the mean reward
    per step of each, and the final ``info`` (the report's figures)."""
    obs, _ = env.reset(seed=seed)
    total = np.zeros(env.num_envs)
    done = np.zeros(env.num_envs, dtype=bool)
    final: dict = {}
    while not done.all():
        u = act(weights, obs)[:, None].astype(np.float32)
        obs, reward, term, trunc, info = env.step(u)
        total += np.where(done, 0.0, reward)
        ended = (term | trunc) & ~done
        for key in ("rmste_deg", "mte_deg", "chatter_mpa_s"):
            if key in info:
                final.setdefault(key, np.full(env.num_envs, np.nan))[ended] = info[key][ended]
        done |= term | trunc
    return total / env.unwrapped.task.n_steps, final


def _ranks(x: np.ndarray) -> np.ndarray:
    r = np.empty(x.size)
    r[np.argsort(x)] = np.arange(x.size)
    return r / (x.size - 1) - 0.5


def train(generations: int = 80, population: int = 32, sigma: float = 0.05,
          lr: float = 0.05, scenario: str = "sine-0.5hz", cycles: int = 2, seed: int = 0,
          log=None, chatter_weight: float | None = None) -> tuple[np.ndarray, list[dict]]:
    """Evolution strategies from the zero policy (dP = 0: both muscles at P0).

    Returns the trained weights and one entry per generation: the mean reward per
    step of the current policy (the centre of the population, evaluated in sub-environment
    0 beside its perturbations) and its RMSTE over the training episode.
    """
    import gymnasium

    import pamsim.gym  # noqa: F401  (registers the environment)

    rng = np.random.default_rng(seed)
    half = population // 2
    extra = {} if chatter_weight is None else {"chatter_weight": chatter_weight}
    env = gymnasium.make_vec("pamsim/PAMJoint-v0", num_envs=2 * half + 1, scenario=scenario,
                             cycles=cycles, **extra)
    w = np.zeros(N_FEATURES)
    m, v = np.zeros_like(w), np.zeros_like(w)
    curve = []
    for g in range(generations):
        eps = rng.standard_normal((half, N_FEATURES))
        rows = np.vstack([w, w + sigma * eps, w - sigma * eps])
        ret, final = episode_returns(env, rows, seed + g)
        curve.append({"generation": g, "episodes": (g + 1) * rows.shape[0],
                      "reward_per_step": float(ret[0]), "rmste_deg": float(final["rmste_deg"][0])})
        if log is not None:
            log(curve[-1])
        shaped = _ranks(ret[1:])
        grad = (shaped[:half] - shaped[half:]) @ eps / (half * sigma)
        m = 0.9 * m + 0.1 * grad
        v = 0.999 * v + 0.001 * grad * grad
        step = lr * (m / (1 - 0.9 ** (g + 1))) / (np.sqrt(v / (1 - 0.999 ** (g + 1))) + 1e-8)
        w = w + step
    env.close()
    return w, curve


def evaluate(weights: np.ndarray, scenario: str = "sine-0.5hz", seed: int = 100) -> dict:
    """The report's figures of the policy over the scenario's ten cycles from rest."""
    import gymnasium

    import pamsim.gym  # noqa: F401  (registers the environment)

    env = gymnasium.make_vec("pamsim/PAMJoint-v0", num_envs=1, scenario=scenario)
    _, final = episode_returns(env, weights[None, :], seed)
    env.close()
    return {k: float(v[0]) for k, v in final.items()}


class Trained:
    """A trained policy as a pamsim controller (``python:examples/gym_es.py:Trained``).

    It keeps what the environment's observation holds: the reference over the preview
    window (the first ``WINDOW`` samples from the scenario, then the ones the loop
    gives, ``preview = WINDOW`` ahead) and its own last commands, and builds the same
    observation (:func:`pamsim.gym.observation`).

    Parameters
    ----------
    model : SOPDTModel
        The design model (its ``ts`` only; the policy needs no model).
    policy : str
        The ``.npz`` file :func:`main` writes.
    scenario : str, optional
        The reference's scenario id (default: the one the policy was trained on).
    period_s : float, optional
        The reference's period [s] (told by pamsim; unused).
    """

    def __init__(self, model, policy: str, scenario: str | None = None,
                 period_s: float | None = None) -> None:
        from pamsim.gym import WINDOW
        from pamsim.trajectories import scenario as trajectory

        saved = np.load(policy)
        self.weights = saved["weights"]
        self.scenario = scenario or str(saved["scenario"])
        self.ts = model.ts
        self.preview = WINDOW
        self.u_min, self.u_max = -0.7, 0.7
        self._head = trajectory(self.scenario).samples(self.ts, WINDOW)
        self.reset()

    def reset(self) -> None:
        from pamsim.gym import WINDOW

        self._ref = list(self._head)
        self._cmds = np.zeros(WINDOW)

    def step(self, y_deg: float, ref_ahead_deg: float) -> float:
        from pamsim.gym import WINDOW, observation

        self._ref.append(ref_ahead_deg)
        window = np.array(self._ref[-(WINDOW + 1):])
        obs = observation(y_deg, self._cmds, window)
        u = float(np.float32(act(self.weights, obs)))  # the action as the env takes it
        self._cmds[1:] = self._cmds[:-1]
        self._cmds[0] = u
        return u


def dfismc_rmste(scenario: str, cycles: int) -> float:
    """The memoryless DFISMC's RMSTE (``variant="delay"``, Table 3's gains) over
    ``cycles`` from rest on the documented plant, as ``pamsim track`` scores it [deg]."""
    from pamsim import TrackSpec, track
    from pamsim.laws import gains

    spec = TrackSpec(scenario, "dfismc", cycles=cycles,
                     gains={**gains("dfismc"), "variant": "delay"})
    return float(track(spec).document["rmste_deg"])


def _plot(curve: list[dict], ten: dict, path: str, scenario: str, cycles: int) -> None:
    from pamsim import plotting

    fig, axes = plotting.subplots(figsize=(6.4, 3.6))
    ax = axes[0, 0]
    ax.plot([c["episodes"] for c in curve], [c["rmste_deg"] for c in curve], "o-", ms=3,
            color="C0", label=f"ES policy, its training episode ({cycles} cycles)")
    ax.axhline(dfismc_rmste(scenario, cycles), color="C0", ls="--", lw=1,
               label=f"DFISMC (delay variant), {cycles} cycles")
    ax.plot([curve[-1]["episodes"]], [ten["rmste_deg"]], "*", ms=11, color="C3",
            label="ES policy trained, 10 cycles")
    ax.axhline(dfismc_rmste(scenario, 10), color="C3", ls="--", lw=1,
               label="DFISMC (delay variant), 10 cycles")
    ax.set_xlabel("training episodes run")
    ax.set_ylabel(f"RMSTE on {scenario} [deg]")
    ax.grid(True, which="both", alpha=0.3)
    plotting.plain_log_axis(ax, "y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    plotting.save(fig, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=80)
    ap.add_argument("--population", type=int, default=32)
    ap.add_argument("--cycles", type=int, default=2, help="reference cycles per training "
                    "episode")
    ap.add_argument("--scenario", default="sine-0.5hz")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="policy.npz")
    ap.add_argument("--plot", default=None, help="the learning curve as a PNG, beside the "
                    "memoryless DFISMC's RMSTE")
    args = ap.parse_args(argv)

    def log(c):
        print(f"generation {c['generation']:3d}: reward/step {c['reward_per_step']:9.3f}, "
              f"RMSTE {c['rmste_deg']:.3f} deg", file=sys.stderr)

    w, curve = train(args.generations, args.population, scenario=args.scenario,
                     cycles=args.cycles, seed=args.seed, log=log)
    np.savez(args.out, weights=w, scenario=args.scenario)
    result = {"ten_cycles": evaluate(w, args.scenario), "curve": curve,
              "budget_episodes": curve[-1]["episodes"], "cycles_per_episode": args.cycles}
    if args.plot:
        _plot(curve, result["ten_cycles"], args.plot, args.scenario, args.cycles)
    print(json.dumps(result))
    return 0 if math.isfinite(result["ten_cycles"]["rmste_deg"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
