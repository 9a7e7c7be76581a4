"""Training-side wrappers. Each changes only how an agent sees the env, never the physics or the reward of record.

``evaluate.py`` reproduces exactly the same decision schedule when it runs a learned
policy (see ``agents.ppo.PPOController``), so metrics stay per base step.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sj_gym._validation import SJGymValueError


class ActionRepeat(gym.Wrapper):
    """Hold each action for ``repeat`` base steps (agent step = repeat * dt); rewards are summed.

    Why: at dt = 0.01 s a discount of 0.99 looks ~1 s ahead, shorter than the open-loop
    unstable mode (time constant 2.2 s); with repeat 5 the same discount spans ~5 s.
    The episode ends at the first base step that terminates or truncates; ``info`` is
    the last base step's, with ``info["repeat_steps"]`` base steps taken.
    """

    def __init__(self, env: gym.Env, repeat: int) -> None:
        if not isinstance(repeat, int) or repeat < 1:
            raise SJGymValueError(f"repeat: expected an int >= 1, got {repeat!r}")
        super().__init__(env)
        self.repeat = repeat

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        total = 0.0
        for i in range(self.repeat):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += reward
            if terminated or truncated:
                break
        info["repeat_steps"] = i + 1
        return obs, total, terminated, truncated, info


class TerminationPenalty(gym.Wrapper):
    """Subtract ``penalty`` from the reward of a terminating step (leaving the safe envelope).

    Why: with a reward of -dt ||e||^2 per step, diverging early can *raise* the return
    (fewer negative rewards). A penalty larger than any episode's ISE removes that incentive.
    """

    def __init__(self, env: gym.Env, penalty: float) -> None:
        if not np.isfinite(penalty) or penalty < 0:
            raise SJGymValueError(f"penalty: expected a finite number >= 0, got {penalty!r}")
        super().__init__(env)
        self.penalty = float(penalty)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward) - (self.penalty if terminated else 0.0), terminated, truncated, info


class RewardScale(gym.RewardWrapper):
    """Multiply rewards by a constant (keeps the return an exact multiple of the ISE)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        if not np.isfinite(scale) or scale <= 0:
            raise SJGymValueError(f"scale: expected a finite number > 0, got {scale!r}")
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: float) -> float:
        return self.scale * float(reward)
