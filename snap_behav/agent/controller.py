"""Former home of the controller: run-time inference moved to :mod:`.policy` (load, act), training
to :mod:`.training` (BC / DAgger / PPO). These names are re-exported for existing imports; new code
imports from those modules."""

from snap_behav.agent.policy import (
    DEFAULT_CONTROLLER,
    DEFAULT_FRAME,
    FRAMES,
    PAPER_CONTROLLER,
    Controller,
    default_controller,
    goal_quadrant,
    jsonable,
    load_controller,
)
from snap_behav.agent.training import (
    TrainConfig,
    load_actor,
    make_ppo,
    train_controller,
    training_layouts,
)

__all__ = ["Controller", "TrainConfig", "train_controller", "make_ppo", "load_actor",
           "training_layouts", "FRAMES", "DEFAULT_FRAME", "goal_quadrant", "load_controller",
           "DEFAULT_CONTROLLER", "PAPER_CONTROLLER", "default_controller", "jsonable"]
