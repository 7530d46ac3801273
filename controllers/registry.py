"""Registry of control laws: a new law is one module plus one entry here."""

from __future__ import annotations

import numpy as np

from controllers.base import Factory, LateralController
from controllers.feedback_feedforward import FeedbackFeedforward
from controllers.gains import ControllerGains
from controllers.learn_from_predecessor import LearnFromPredecessor
from controllers.look_ahead import LookAheadFollower
from controllers.pure_pursuit import PurePursuit
from controllers.stanley import Stanley
from latcosim.channel import Information
from latcosim.vehicle import BicycleParameters

STRATEGIES: dict[str, Factory] = {
    "ff": FeedbackFeedforward,
    "lfp": LearnFromPredecessor,
    "pure_pursuit": PurePursuit,
    "stanley": Stanley,
    "look_ahead": LookAheadFollower,
}


def make_controller(gains: ControllerGains, parameters: BicycleParameters,
                    leaders: np.ndarray | int, spacing: float, information: Information | None = None) -> LateralController:
    """Instantiate the control law named by ``gains.strategy`` for the vehicles of
    ``leaders`` (mask of platoon leaders, or one platoon's size)."""
    try:
        factory = STRATEGIES[gains.strategy]
    except KeyError:
        raise ValueError(
            f"unknown strategy '{gains.strategy}' (choose one of {', '.join(STRATEGIES)})"
        ) from None
    return factory(gains, parameters, leaders, spacing, information or Information())
