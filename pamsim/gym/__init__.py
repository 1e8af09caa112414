"""The rig as a Gymnasium environment: ``pamsim/PAMJoint-v0`` (the ``gym`` extra).

Importing this module registers the environment with Gymnasium 1.x, so either of

    import gymnasium, pamsim.gym
    gymnasium.register_envs(pamsim.gym)
    env = gymnasium.make("pamsim/PAMJoint-v0", scenario="sine-0.5hz")

    env = gymnasium.make("pamsim.gym:pamsim/PAMJoint-v0")       # imports it itself

gives :class:`PAMJointEnv`, and ``gymnasium.make_vec("pamsim/PAMJoint-v0", num_envs=64)``
gives :class:`PAMJointVectorEnv`, the same environment with its rigs stepped in C.
docs/gym.md describes the spaces, the reward, the randomisation and the speed.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError:  # the optional extra is not installed
    raise ImportError("pamsim.gym needs Gymnasium 1.x, the 'gym' extra: "
                      "pip install 'pamsim[gym]'") from None

if not gymnasium.__version__.split(".")[0].isdigit() or int(
        gymnasium.__version__.split(".")[0]) != 1:
    raise ImportError(f"pamsim.gym needs Gymnasium 1.x (the 'gym' extra: pip install "
                      f"'pamsim[gym]'), found {gymnasium.__version__}")

from .env import PAMJointEnv, make_spaces  # noqa: E402
from .task import (  # noqa: E402
    CHATTER_WEIGHT,
    METRIC_KEYS,
    RANDOMIZATION_MODE,
    START_OPTIONS,
    WINDOW,
    ActionError,
    Task,
    make_task,
    observation,
    randomized_params,
)
from .vector import PAMJointVectorEnv  # noqa: E402

__all__ = ["ENV_ID", "PAMJointEnv", "PAMJointVectorEnv", "ActionError", "Task", "make_task",
           "make_spaces", "observation", "randomized_params", "WINDOW", "CHATTER_WEIGHT",
           "START_OPTIONS", "RANDOMIZATION_MODE", "METRIC_KEYS"]

#: The environment's id in Gymnasium's registry.
ENV_ID = "pamsim/PAMJoint-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="pamsim.gym.env:PAMJointEnv",
                       vector_entry_point="pamsim.gym.vector:PAMJointVectorEnv")
