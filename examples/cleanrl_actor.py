"""A CleanRL-style deterministic actor (``torch.nn.Module``), scored on the suites as it is.

    python evaluate.py --suite all --controllers "cleanrl=examples/cleanrl_actor.py:actor" --out results/cleanrl

sj-gym calls the module on float32 observations, ``(16,)`` or a batch ``(N, 16)``, under ``torch.no_grad()``; its
output is the action (six numbers in [-1, 1]). Here the weights are a seeded random init: load yours with
``actor.load_state_dict(torch.load(PATH))``.
"""

from __future__ import annotations

import torch
from torch import nn


class Actor(nn.Module):
    """CleanRL's DDPG/TD3 actor shape: MLP, tanh output (here scaled into the env's [-1, 1] action box)."""

    def __init__(self, obs_dim: int = 16, act_dim: int = 6, hidden: int = 32) -> None:
        super().__init__()
        self.fc1, self.fc2, self.fc_mu = nn.Linear(obs_dim, hidden), nn.Linear(hidden, hidden), nn.Linear(hidden, act_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = torch.relu(self.fc2(torch.relu(self.fc1(x))))
        return torch.tanh(self.fc_mu(x))


torch.manual_seed(0)
actor = Actor()
