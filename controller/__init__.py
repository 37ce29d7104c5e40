# Force-feedback grasp controller: the pure law, its state machine and the loop that runs it.
"""controller: the paper's force-feedback synergy controller."""

from controller.law import (
    ACTIVE_FINGERS,
    Command,
    ControllerState,
    GraspType,
    Hold,
    Mode,
    Observation,
    Request,
    step,
)
from controller.params import ControllerParams, ParamsError

__all__ = [
    "ACTIVE_FINGERS",
    "Command",
    "ControllerParams",
    "ControllerState",
    "GraspType",
    "Hold",
    "Mode",
    "Observation",
    "ParamsError",
    "Request",
    "step",
]
