"""tabletop: the table-cleaning task of *Contextual Affordances for Safe Exploration in Robotic
Scenarios* (Ye et al., 2024) as Gymnasium environments over the project's Rust core.

- ``gymnasium.make("tabletop/Grid-3x1-v0")``: the paper's grid rules, one id per shipped scene;
  ``tabletop/Physics-3x1-v0``: the same task carried out by a simulated arm (rapier).
- ``tabletop.GridVectorEnv``: many grid environments stepped in one call in Rust
  (``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")``);
  ``tabletop.PhysicsVectorEnv``: many physics environments stepped in parallel.
- ``PhysicsEnv(observation="cameras")``: RGB, depth and segmentation from the arm's cameras;
  ``render_mode="rgb_array"`` on both envs, for ``gymnasium.wrappers.RecordVideo``.
- ``env.action_masks()`` and ``info["action_mask"]``: the afforded actions.
- ``tabletop.train(...)``: the project's SARSA learner, as ``tabletop train`` runs it.
- ``tabletop.load_dataset(folder)``: a physical dataset's rows and camera frames, as numpy arrays.
"""

from tabletop._core import ACTION_NAMES, VERSION as __version__, camera_configs
from tabletop.datasets import PhysicalDataset, load_dataset
from tabletop.envs import GridEnv, PhysicsEnv
from tabletop.registration import ids, register_envs
from tabletop.training import TrainResult, train
from tabletop.vector import GridVectorEnv, PhysicsVectorEnv

register_envs()

__all__ = [
    "ACTION_NAMES",
    "GridEnv",
    "GridVectorEnv",
    "PhysicalDataset",
    "PhysicsEnv",
    "PhysicsVectorEnv",
    "TrainResult",
    "camera_configs",
    "ids",
    "load_dataset",
    "train",
]
