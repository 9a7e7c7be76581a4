"""Run controllers on the frozen benchmark suites: the same episodes for every controller, metrics per episode.

A controller spec is ``NAME`` or ``LABEL=NAME``; ``ppo:GLOB`` may match several run
directories (training seeds), which become the runs of one row. Classical controllers are
deterministic and have one run.
"""

from __future__ import annotations

import glob
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.evaluation import EpisodeRecord, episode_metrics, run_episode
from sj_gym.suites import FAULT_SUITES, Suite


class ControllerSpecError(ValueError):
    """A controller spec that names nothing runnable."""


@dataclass(frozen=True)
class ControllerSpec:
    """One leaderboard row: a label and the controller name of each of its runs (training seeds)."""

    label: str
    runs: tuple[str, ...]
    learned: bool = False

    @property
    def n_runs(self) -> int:
        return len(self.runs)


def parse_controllers(text: str) -> list[ControllerSpec]:
    """``"adaptive-inverse,ppo-paper=ppo:policies/ppo/SyntheticJet-v0_*"`` -> specs (globs expanded, sorted)."""
    from agents import CONTROLLER_NAMES, ORACLE_CONTROLLERS, PRIOR_CONTROLLERS

    specs: list[ControllerSpec] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        label, _, name = item.partition("=") if "=" in item.split(":")[0] else ("", "", item)
        if name.startswith("ppo:"):
            pattern = name[4:]
            paths = sorted(glob.glob(pattern)) if any(c in pattern for c in "*?[") else [pattern]
            if not paths:
                raise ControllerSpecError(f"--controllers: {name!r} matches no run directory or model file")
            specs.append(ControllerSpec(label or name, tuple(f"ppo:{p}" for p in paths), learned=True))
        elif name in PRIOR_CONTROLLERS or name in ORACLE_CONTROLLERS:
            specs.append(ControllerSpec(label or name, (name,)))
        else:
            raise ControllerSpecError(
                f"--controllers: expected names from {list(CONTROLLER_NAMES)} (optionally LABEL=NAME), got {item!r}"
            )
    if not specs:
        raise ControllerSpecError("--controllers: expected at least one controller")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise ControllerSpecError(f"--controllers: labels must be unique, got {labels}")
    return specs


@dataclass
class SuiteResult:
    suite: Suite
    records: list[dict[str, Any]] = field(default_factory=list)
    examples: dict[str, EpisodeRecord] = field(default_factory=dict)  # label -> first episode, first run
    wall_s: float = 0.0


def run_suite(suite: Suite, specs: list[ControllerSpec], verbose: bool = False) -> SuiteResult:
    """Every run of every spec on every episode of ``suite``, in the same order; one metrics record each.

    Learned policies are loaded once per suite (their inputs depend on the prior only, the
    same for all of a suite's episodes); the others are built per episode from its env's
    prior (the oracle: handed that episode's truth).
    """
    from agents import make_controller

    result = SuiteResult(suite)
    cached: dict[str, Any] = {}
    start = time.perf_counter()
    for idx, ep in enumerate(suite.episodes):
        env = ep.make_env()
        for spec in specs:
            for run_idx, name in enumerate(spec.runs):
                if name.startswith("ppo:"):
                    ctrl = cached.get(name) or cached.setdefault(name, make_controller(name, env))
                else:
                    ctrl = make_controller(name, env)
                rec = run_episode(env, ctrl, ep.seed, record_estimates=False)
                m = episode_metrics(rec, ctrl, ep.env_id, ep.seed, idx, fault_time=ep.fault_time)
                m.update(suite=suite.id, controller=spec.label, run=run_idx, run_name=name)
                result.records.append(m)
                if idx == 0 and run_idx == 0:
                    result.examples[spec.label] = rec
        env.close()
        if verbose and (idx + 1) % 10 == 0:
            print(f"  {suite.id}: {idx + 1}/{len(suite.episodes)} episodes, {time.perf_counter() - start:.0f} s", flush=True)
    result.wall_s = time.perf_counter() - start
    return result


def fault_suites(names: list[str]) -> list[str]:
    return [n for n in names if n in FAULT_SUITES]


def policy_dirs(specs: list[ControllerSpec]) -> list[Path]:
    return [Path(r[4:]) for s in specs for r in s.runs if r.startswith("ppo:")]
