"""The controllers, the learners and the benchmark around sj_gym, in layers (each imports only those below it):

- :mod:`agents.config` and :mod:`agents.files`: the scripts' typed configs and atomic result files;
- :mod:`agents.controllers`: the paper's controller, the baselines, the oracle and third-party controllers, one
  registry (:data:`agents.controllers.CONTROLLERS`);
- :mod:`agents.benchmark`: episodes and their metrics, the frozen suites' runs, statistics, the leaderboard,
  shipped scores and reports;
- :mod:`agents.learning`: the learning algorithms (one registry, :data:`agents.learning.algorithms.ALGORITHMS`), their
  training envs, training runs, Ray Tune sweeps, learned policies as controllers, export and model cards;
- :mod:`agents.cli`: the two commands behind ``train.py`` and ``evaluate.py``.
"""

from __future__ import annotations

import agents.learning  # noqa: F401  (registers the learned policies' loader: policy:, ppo:)
from agents.controllers import Controller, UnknownControllerError, make_controller

__all__ = ["Controller", "UnknownControllerError", "make_controller"]
