"""Controllers for sj_gym envs, all behind :class:`~agents.controllers.base.Controller`: the paper's adaptive inverse,
the classical baselines, the perfect-inverse oracle, residual policies' base and third-party controllers.

``make_controller(name, env)`` builds one through :data:`~agents.controllers.registry.CONTROLLERS` from the env's
*prior*; only a controller registered as an oracle is handed the env's truth, explicitly.
"""

from __future__ import annotations

from agents.controllers.adaptive_inverse import (
    AdaptiveInverseController,
    BaselineInverseController,
    FixedInverseController,
    InverseController,
    PerfectInverseController,
)
from agents.controllers.base import Controller
from agents.controllers.registry import (
    CONTROLLERS,
    ControllerEntry,
    UnknownControllerError,
    controller_names,
    is_builtin,
    make_controller,
    policy_prefixes,
    register,
    unregister,
)

__all__ = [
    "CONTROLLERS",
    "AdaptiveInverseController",
    "BaselineInverseController",
    "Controller",
    "ControllerEntry",
    "FixedInverseController",
    "InverseController",
    "PerfectInverseController",
    "UnknownControllerError",
    "controller_names",
    "is_builtin",
    "make_controller",
    "policy_prefixes",
    "register",
    "unregister",
]
