"""Controllers for sj_gym envs, all behind :class:`agents.base.Controller`.

``make_controller(name, env)`` builds one from the env's *prior*; only the oracle
``perfect-inverse`` is handed the env's truth, explicitly.
"""

from __future__ import annotations

from typing import Any

from agents.adaptive_inverse import (
    AdaptiveInverseController,
    BaselineInverseController,
    FixedInverseController,
    InverseController,
    PerfectInverseController,
)
from agents.base import Controller

PRIOR_CONTROLLERS = {
    "adaptive-inverse": AdaptiveInverseController,
    "fixed-inverse": FixedInverseController,
    "baseline-inverse": BaselineInverseController,
}
ORACLE_CONTROLLERS = {"perfect-inverse": PerfectInverseController}
POLICY_PREFIXES = ("policy:", "ppo:")  # a learned policy of a train.py run; ``ppo:`` is the older alias, same results
CONTROLLER_NAMES = (*PRIOR_CONTROLLERS, *ORACLE_CONTROLLERS, "policy:RUN_DIR", "PATH.py:NAME", "package.module:NAME")


class UnknownControllerError(ValueError):
    """A controller name that is not one of :data:`CONTROLLER_NAMES`."""


def make_controller(name: str, env: Any) -> Controller:
    """Build controller ``name`` for ``env`` (a gymnasium env, wrapped or not).

    ``policy:PATH`` (alias ``ppo:PATH``) loads a learned policy from a run directory or model file;
    ``PATH.py:NAME`` and ``package.module:NAME`` a third-party policy or factory (:mod:`agents.external`).
    """
    base = env.unwrapped
    if name in PRIOR_CONTROLLERS:
        return PRIOR_CONTROLLERS[name](base.prior)
    if name in ORACLE_CONTROLLERS:
        if hasattr(base, "num_envs"):  # a batched env: one truth per sub-env
            truth: Any = lambda: [base.reveal_truth(i) for i in range(base.num_envs)]  # noqa: E731
        else:
            truth = base.reveal_truth
        return ORACLE_CONTROLLERS[name](base.prior, truth=truth, duration=base.scenario.duration)
    prefix, _, path = name.partition(":")
    if f"{prefix}:" in POLICY_PREFIXES:
        from agents.policy import PolicyController

        return PolicyController.load(path, env, prefix=prefix)
    from agents.external import is_external, make_external

    if is_external(name):  # a third-party policy or factory: PATH.py:NAME or package.module:NAME (agents.external)
        return make_external(name, base.prior)
    raise UnknownControllerError(f"controller: expected one of {list(CONTROLLER_NAMES)}, got {name!r}")


__all__ = [
    "CONTROLLER_NAMES",
    "AdaptiveInverseController",
    "BaselineInverseController",
    "Controller",
    "FixedInverseController",
    "InverseController",
    "POLICY_PREFIXES",
    "PerfectInverseController",
    "UnknownControllerError",
    "make_controller",
]
