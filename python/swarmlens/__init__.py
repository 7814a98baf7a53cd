"""swarmlens from Python: its Rapier robot-swarm worlds as PettingZoo and vectorised environments, its
trained models, and the explanations of any policy (Agent Response Maps, SHAP values).

>>> import swarmlens
>>> env = swarmlens.parallel_env("worlds/pursuit_open.toml", seed=1)
>>> obs, infos = env.reset()
"""

from ._native import SwarmlensError, controller_help
from .env import ParallelEnv, parallel_env
from .explain import Policy, ShapValues, arm, arm_probes, shap
from .vector import VecEnv

__all__ = [
    "ParallelEnv",
    "Policy",
    "ShapValues",
    "SwarmlensError",
    "VecEnv",
    "arm",
    "arm_probes",
    "controller_help",
    "parallel_env",
    "shap",
]
__version__ = "0.1.0"
