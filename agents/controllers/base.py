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
    """``reset(seed)`` at each episode start, then ``act(obs) -> action`` once per step.

    ``name`` identifies it in metrics; ``estimates()`` returns its internal estimates
    (copies) for logging, empty if it has none; ``diagnostics()`` returns counters
    such as assumption-(7) violations.
    """

    name: str = "controller"

    @abstractmethod
    def reset(self, seed: int | None = None) -> None: ...

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray: ...

    def estimates(self) -> dict[str, np.ndarray]:
        return {}

    def diagnostics(self) -> dict[str, Any]:
        return {}
