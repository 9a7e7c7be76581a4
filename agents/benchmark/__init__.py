"""Scoring controllers: episodes and their metrics (:mod:`~agents.benchmark.episodes`), the plain paired evaluation
(:mod:`~agents.benchmark.evaluation`), the frozen suites' runs (:mod:`~agents.benchmark.runner`,
:mod:`~agents.benchmark.scoring`), the statistics (:mod:`~agents.benchmark.statistics`), the leaderboard
(:mod:`~agents.benchmark.leaderboard`), robustness sweeps, the pinned shipped scores and their cross-CPU checks,
figures and the reports the docs include (:mod:`~agents.benchmark.reports`)."""
