"""The plant: the MuJoCo rig, the paper's linear model as a plant, and their parameters.

- :mod:`.params`: :class:`PlantParams`, every physical parameter and its source;
- :mod:`.plugin`: the MuJoCo plugin library that carries the rig's physics
  (``mjcf/plugin/pam.c``): found, built on first use, checked against MuJoCo, loaded;
- :mod:`.mjcf_model`: ``mjcf/rig.xml`` compiled with a set of parameters;
- :mod:`.mujoco_plant`: :class:`Plant`, the MuJoCo rig stepped once per control period;
- :mod:`.linear`: :class:`LinearPlant`, eq. 4 as a plant (mismatch, noise);
- :mod:`.factory`: :class:`PlantFactory`, fresh plants for runs in worker processes;
- :mod:`.authority`: how far the plant can move, open loop, with the whole input;
- :mod:`.capacity`, :mod:`.stiffness`: the heaviest load it swings, the stiffness P0 sets.

Fitting :class:`PlantParams` to evidence is a job above the plant
(:mod:`pamsim.calibration`).
"""

from .authority import authority
from .factory import DEFAULT_SEED, PLANT_KINDS, PlantFactory, make_plant
from .linear import LinearPlant
from .mjcf_model import build_model, rig_xml, scene_xml
from .mujoco_plant import PHYSICS_SUBSTEPS, STATE_KEYS, Plant
from .params import PlantParams

__all__ = ["Plant", "PlantParams", "LinearPlant", "PlantFactory", "make_plant", "authority",
           "build_model", "rig_xml", "scene_xml", "STATE_KEYS", "PHYSICS_SUBSTEPS",
           "PLANT_KINDS", "DEFAULT_SEED"]
