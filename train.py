"""Train a learned contender on an sj_gym env, then compare it with the paper's controller on the same episodes.

``python train.py`` (no arguments) is the project's main job: PPO on ``sj_gym/SyntheticJet-v0`` with the committed
defaults (configs/ppo.yml), then an evaluation against the adaptive inverse and the fixed inverse, printed as a table.
``--algo residual-ppo | recurrent-ppo`` trains the other contenders; ``--seeds 0-4`` or ``--tune N`` runs a sweep of
such runs on Ray Tune. The work is the library's: :func:`agents.learning.training.train` (one run directory, resumable,
checkpointed on SIGINT/SIGTERM, locked while in use) and :func:`agents.learning.tuning.sweep_main`.
"""

from __future__ import annotations

import sys

from agents.cli.commands import run_cli
from agents.cli.commands import train_main as main

if __name__ == "__main__":
    sys.exit(run_cli(main))
