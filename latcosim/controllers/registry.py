"""Registry of control laws: a new law is one module plus one entry here."""

from __future__ import annotations

import numpy as np

from latcosim.controllers.base import Factory, LateralController
from latcosim.controllers.feedback_feedforward import FeedbackFeedforward
from latcosim.controllers.gains import ControllerGains
from latcosim.controllers.learn_from_predecessor import LearnFromPredecessor
from latcosim.controllers.look_ahead import LookAheadFollower
from latcosim.controllers.pure_pursuit import PurePursuit
from latcosim.controllers.stanley import Stanley
from latcosim.information.channel import Information
from latcosim.vehicle.bicycle import BicycleParameters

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
