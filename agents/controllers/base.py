"""The interface every controller implements: the paper's, the classical baselines and learned policies."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

# Observation layout of every sj_gym env (see sj_gym.env.SyntheticJetEnv).
X = slice(0, 3)
XM = slice(3, 6)
R = 6
D = slice(7, 13)


class Controller(ABC):
    """The contract of every controller, built-in or third-party, single env or batched suite.

    - ``reset(seed)`` at each episode start (of every row of a batch: a batched suite starts its episodes together).
    - ``act(obs) -> action``: ``obs`` is the env's float32 observation, ``(16,)``, or ``(N, 16)`` for a batched suite
      (row i is episode i); the action is ``(6,)`` or ``(N, 6)``, finite, the env's normalized action. Row i's
      action depends on row i's observations only (never on the batch size or the other rows), so a suite flown as
      one batch gives every episode the numbers it gets alone.
    - ``diagnostics()``: counters such as assumption-(7) violations; in a batch each value is an ``(N,)`` array or a
      list with one entry per row (the benchmark records row i's), else a scalar for every row.
    - ``estimates()``: internal estimates (copies) for logging, empty if it has none.
    - ``desired_deflection()``: the desired deflection u_d (deg) its last ``act`` formed, for a controller that forms
      one (the inverse family), else None; the paper's figures plot it.
    - ``stacks_with(other)`` and ``stacked(runs)``, optional: runs that fly one pipeline (a contender's training
      seeds) may share one batch, run j on rows ``[j n, (j + 1) n)``, each row with the bits it gets alone; the
      default stacks with nothing.

    A controller is built from the env's prior only (:func:`agents.controllers.make_controller`); only one
    registered as an oracle is handed the truth.
    """

    name: str = "controller"

    @abstractmethod
    def reset(self, seed: int | None = None) -> None: ...

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray: ...

    def estimates(self) -> dict[str, np.ndarray]:
        return {}

    def desired_deflection(self) -> np.ndarray | None:
        return None

    def diagnostics(self) -> dict[str, Any]:
        return {}

    def stacks_with(self, other: Controller) -> bool:
        return False

    def stacked(self, runs: list[Controller]) -> Controller:
        """One controller flying ``runs`` (this one first, each :meth:`stacks_with` it) on equal blocks of rows."""
        raise NotImplementedError(f"{type(self).__name__} does not stack")
