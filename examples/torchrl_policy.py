"""A TorchRL policy (``TensorDictModule`` reading ``"observation"``, writing ``"action"``), scored as it is.

    python evaluate.py --suite all --controllers "torchrl=examples/torchrl_policy.py:policy" --out results/torchrl

The same module works on ``GymEnv("sj_gym/SyntheticJet-v0")`` in TorchRL's own loops.
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn

torch.manual_seed(0)
policy = TensorDictModule(
    nn.Sequential(nn.Linear(16, 32), nn.Tanh(), nn.Linear(32, 6), nn.Tanh()), in_keys=["observation"], out_keys=["action"]
)
