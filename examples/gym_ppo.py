"""PPO from stable-baselines3 on ``pamsim/PAMJoint-v0`` (optional; no test needs it).

stable-baselines3 and PyTorch are not pamsim dependencies: install them yourself
(``pip install "stable-baselines3>=2.3"``), then::

    python examples/gym_ppo.py --timesteps 2000000 --out ppo_pamjoint

stable-baselines3 steps its own vector of environments (its ``VecEnv`` is not
Gymnasium's ``VectorEnv``), so this example gives it eight copies of the single
environment; the reward, the observation and the episode are the same as the
vectorised environment's (docs/gym.md). The observation is in degrees and MPa:
``VecNormalize`` scales it, and the reward, for the networks.
"""

from __future__ import annotations

import argparse


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=2_000_000)
    ap.add_argument("--scenario", default="sine-0.5hz")
    ap.add_argument("--cycles", type=int, default=2, help="reference cycles per episode")
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--out", default="ppo_pamjoint")
    args = ap.parse_args(argv)

    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    import pamsim.gym

    gymnasium.register_envs(pamsim.gym)
    env = make_vec_env(pamsim.gym.ENV_ID, n_envs=args.envs, seed=0,
                       env_kwargs={"scenario": args.scenario, "cycles": args.cycles})
    env = VecNormalize(env, norm_obs=True, norm_reward=True, gamma=0.995)
    model = PPO("MlpPolicy", env, n_steps=1024, batch_size=512, gamma=0.995,
                gae_lambda=0.95, learning_rate=3e-4, verbose=1, seed=0)
    model.learn(total_timesteps=args.timesteps)
    model.save(args.out)
    env.save(f"{args.out}_vecnormalize.pkl")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
