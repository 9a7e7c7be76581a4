"""Registered reward terms: a training option that is one :func:`register_term` call, its key (name, kind, default,
doc: the schema) and its cost.

From that one declaration the spec reads the option (:attr:`~agents.learning.hyperparams.TrainingSpec.terms`),
coerces and validates it (``<source>: <key> expected <kind>, got <value>``), lists it in the docs' key table and in
``--hp-overrides``' help, and records it in a run's ``config.json``; the training pipeline subtracts its cost
(:class:`~agents.learning.pipeline.TrainingReward`: after the control cost, before the scale), the single-env path
(``--vec-env dummy | subproc``) through :class:`TermCost` the same numbers, and a learner that does not implement
it refuses it by name (``--algo jax-ppo``). The reward of record stays the env's: evaluation never reads a term.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from agents.learning.schema import Key


class Cost(Protocol):
    """A term's per-row cost for ``n`` rows: restarted on (re)starting rows, then called after every base step with the
    env's batched info (``e``, ``u``, ... as (n, ...) arrays) and the rows that took the step (``None``: all)."""

    def restart(self, mask: np.ndarray) -> None: ...

    def __call__(self, info: dict[str, Any], active: np.ndarray | None) -> np.ndarray: ...


@dataclass(frozen=True)
class RewardTerm:
    """A registered option: its key, and ``make(value, dt, n)``, the cost of ``n`` rows at the option's value."""

    key: Key
    make: Callable[[Any, float, int], Cost]


TERMS: dict[str, RewardTerm] = {}


def register_term(key: Key, make: Callable[[Any, float, int], Cost]) -> None:
    """Register a reward term under its key's name (the spec refuses a name its own keys or a learner's hold:
    :func:`agents.learning.hyperparams.term_keys`)."""
    if key.name in TERMS:
        raise ValueError(f"register_term: {key.name!r} is already registered")
    key.kind(key.default, key.name, "register_term (the default)")
    TERMS[key.name] = RewardTerm(key, make)


def unregister_term(name: str) -> None:
    TERMS.pop(name)


def costs(values: dict[str, Any], dt: float, n: int) -> list[Cost]:
    """The costs of a spec's term values, in the spec's order."""
    return [TERMS[name].make(value, dt, n) for name, value in values.items()]


class TermCost(gym.Wrapper):
    """One registered term on a single env, the single-env path's view of the pipeline's cost (a batch of one row):
    the reward minus the cost of each step."""

    def __init__(self, env: gym.Env, cost: Cost) -> None:
        super().__init__(env)
        self.cost = cost
        self._all = np.ones(1, dtype=bool)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        out = self.env.reset(**kwargs)
        self.cost.restart(self._all)
        return out

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        batch = {k: np.asarray(v)[None] for k, v in info.items() if isinstance(v, (np.ndarray, float, int, bool))}
        return obs, float(reward - self.cost(batch, None)[0]), terminated, truncated, info
