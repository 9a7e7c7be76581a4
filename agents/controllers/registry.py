"""The controller registry: every controller a name can build, the built-in ones and third-party specs alike.

An entry is an entry point (``"module:attribute"``, as in ``gymnasium.register``) and a kind that says what the
builder is handed:

- ``prior``: ``cls(prior)``, the env's prior only (the paper's controller and the classical baselines);
- ``oracle``: ``cls(prior, truth=..., duration=...)``, the env's hidden truth, explicitly (a named oracle only);
- ``policy``: a prefix (``policy:PATH``); ``loader(path, env, prefix=...)`` builds a learned policy from a run folder.

A name no entry holds is tried as a third-party spec (``PATH.py:NAME`` or ``package.module:NAME``,
:mod:`agents.controllers.external`). Entry points are imported when a controller is built, so the registry names
controllers of every layer (a learned policy's loader lives in :mod:`agents.learning`) without importing them.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Literal

from agents.controllers.base import Controller
from agents.errors import InputError

Kind = Literal["prior", "oracle", "policy"]


@dataclass(frozen=True)
class ControllerEntry:
    """One registered controller: ``name`` (a policy entry's name ends with ``:``), where it is built, what it is handed."""

    name: str
    entry_point: str
    kind: Kind
    summary: str

    def load(self) -> Any:
        module, _, attr = self.entry_point.partition(":")
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj


CONTROLLERS: dict[str, ControllerEntry] = {}


class UnknownControllerError(InputError):
    """A controller name that no entry of :data:`CONTROLLERS` holds and that is not a third-party spec."""


def register(name: str, entry_point: str, kind: Kind, summary: str) -> ControllerEntry:
    """Add a controller to :data:`CONTROLLERS` (a ``policy`` entry's name is its prefix, ending with ``:``)."""
    if kind not in ("prior", "oracle", "policy"):
        raise ValueError(f"register: kind expected 'prior', 'oracle' or 'policy', got {kind!r}")
    if (kind == "policy") != name.endswith(":"):
        raise ValueError(f"register: a policy entry's name is a prefix ending with ':' and no other is; got {name!r} ({kind})")
    if ":" not in entry_point:
        raise ValueError(f"register: entry_point expected 'module:attribute', got {entry_point!r}")
    if name in CONTROLLERS:
        raise ValueError(f"register: {name!r} is already registered ({CONTROLLERS[name].entry_point})")
    entry = CONTROLLERS[name] = ControllerEntry(name, entry_point, kind, summary)
    return entry


def unregister(name: str) -> None:
    """Remove an entry (a test's toy controller)."""
    CONTROLLERS.pop(name)


_INVERSE = "agents.controllers.adaptive_inverse"
register("adaptive-inverse", f"{_INVERSE}:AdaptiveInverseController", "prior", "the paper's adaptive inverse (Eqs. 6, 13-16)")
register("fixed-inverse", f"{_INVERSE}:FixedInverseController", "prior", "the inverse at the prior's nominal parameters")
register("baseline-inverse", f"{_INVERSE}:BaselineInverseController", "prior", "the inverse at the baseline jet (Table 2)")
register(
    "tuned-adaptive-inverse", "agents.controllers.tuned:TunedAdaptiveInverseController", "prior",
    "the adaptive inverse at gains and Lyapunov weights tuned on validation episodes (the paper's proof intact)",
)  # fmt: skip
register(
    "augmented-inverse", "agents.controllers.augmented:AugmentedErrorInverse", "prior",
    "the adaptive inverse with the augmented error: laws whose V_a never rises, whatever the correction or saturation",
)  # fmt: skip
register("perfect-inverse", f"{_INVERSE}:PerfectInverseController", "oracle", "the inverse with the true parameters (oracle)")
# the learned policies' prefixes (policy:, ppo:) are registered by agents.learning itself, the layer that loads them


def names_of(kind: Kind) -> tuple[str, ...]:
    return tuple(n for n, e in CONTROLLERS.items() if e.kind == kind)


def controller_names() -> tuple[str, ...]:
    """What ``--controllers`` accepts, for help and error texts."""
    return (*names_of("prior"), *names_of("oracle"), "policy:RUN_DIR", "PATH.py:NAME", "package.module:NAME")


def policy_prefixes() -> tuple[str, ...]:
    return names_of("policy")


def is_builtin(name: str) -> bool:
    """A registered prior or oracle controller's name."""
    return name in CONTROLLERS and CONTROLLERS[name].kind != "policy"


def make_controller(name: str, env: Any) -> Controller:
    """Build controller ``name`` for ``env`` (a gymnasium env, single or batched, wrapped or not).

    A prior entry gets ``env.unwrapped.prior``; an oracle entry the truth as well (for a batched env, one truth per
    sub-env, read at each reset); ``PREFIX:PATH`` a policy entry's loader; anything else a third-party spec.
    """
    base = env.unwrapped
    entry = CONTROLLERS.get(name)
    if entry is not None and entry.kind == "prior":
        return entry.load()(base.prior)
    if entry is not None and entry.kind == "oracle":
        if hasattr(base, "num_envs"):  # a batched env: one truth per sub-env
            truth: Any = lambda: [base.reveal_truth(i) for i in range(base.num_envs)]  # noqa: E731
        else:
            truth = base.reveal_truth
        return entry.load()(base.prior, truth=truth, duration=base.scenario.duration)
    prefix, sep, path = name.partition(":")
    policy = CONTROLLERS.get(f"{prefix}{sep}")
    if sep and policy is not None and policy.kind == "policy":
        return policy.load()(path, env, prefix=prefix)
    from agents.controllers.external import is_external, make_external

    if is_external(name):
        return make_external(name, base.prior)
    raise UnknownControllerError(f"controller: expected one of {list(controller_names())}, got {name!r}")
