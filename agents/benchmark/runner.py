"""Run controllers on the frozen benchmark suites: the same episodes for every controller, metrics per episode.

A ``--controllers`` item is ``NAME`` or ``LABEL=NAME``; ``policy:GLOB`` may match several run directories (training
seeds), which become the runs of one :class:`BoardRow`. Classical controllers are deterministic and have one run.
"""

from __future__ import annotations

import dataclasses
import glob
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.benchmark.episodes import EpisodeRecord, episode_metrics
from agents.controllers.external import ControllerError, is_external
from agents.errors import InputError
from sj_gym.suites import Suite


class ControllerNameError(InputError):
    """A ``--controllers`` item (a name, ``LABEL=NAME``, a policy glob) that names nothing runnable."""


class SuiteRunError(InputError):
    """A controller failed on a suite: the message names the controller, the suite, the episode and the step."""

    @classmethod
    def at(cls, label: str, suite: str, episode: int | None, exc: ControllerError) -> SuiteRunError:
        where = f"episode {episode}" if episode is not None else "every episode (one batch)"
        step = "before the first step" if exc.step is None else f"step {exc.step}"
        return cls(f"controller {label!r}, suite {suite}, {where}, {step}: {exc.message}")


@dataclass(frozen=True)
class BoardRow:
    """One leaderboard row: a label and the controller name of each of its runs (training seeds)."""

    label: str
    runs: tuple[str, ...]
    learned: bool = False

    @property
    def n_runs(self) -> int:
        return len(self.runs)


def split_controllers(text: str) -> list[str]:
    """Split a ``--controllers`` list on the commas outside double quotes; the quotes group and are dropped.

    ``'adaptive-inverse,"ppo=policy:runs/sweep__seeds0,2/*"'`` -> ``["adaptive-inverse", "ppo=policy:runs/sweep__seeds0,2/*"]``:
    quote a path that holds a comma (or leading or trailing spaces).
    """
    items, cur, quoted, inside = [], [], False, False
    for ch in text:
        if ch == '"':
            inside, quoted = not inside, True
        elif ch == "," and not inside:
            items.append(("".join(cur), quoted))
            cur, quoted = [], False
        else:
            cur.append(ch)
    if inside:
        raise ControllerNameError(f"--controllers: expected closing double quote in {text!r}")
    items.append(("".join(cur), quoted))
    return [item if quoted else item.strip() for item, quoted in items if quoted or item.strip()]


def expand_paths(pattern: str) -> list[str]:
    """A path as it is when it exists (commas, spaces and glob characters included), else its glob matches, sorted."""

    if os.path.exists(pattern) or not any(c in pattern for c in "*?["):
        return [pattern]
    return sorted(glob.glob(pattern))


def is_policy(name: str) -> bool:
    """``policy:PATH`` (or the legacy alias ``ppo:PATH``): a learned policy of a train.py run."""
    from agents.controllers import policy_prefixes

    return name.startswith(policy_prefixes())


def parse_controllers(text: str | list[str]) -> list[BoardRow]:
    """``"adaptive-inverse,ppo-paper=policy:policies/ppo/SyntheticJet-v0_*"`` (or the items as a list) -> specs.

    A policy path may be a glob (its matches, sorted, are the row's runs); quote an item whose path holds a comma
    (:func:`split_controllers`). ``ppo:`` is a legacy alias of ``policy:`` (identical results),
    kept because committed results name their rows with it (``docs/data/sweep_*.json``, ``ppo_*_summary.json``).
    """
    from agents.controllers import controller_names, is_builtin

    specs: list[BoardRow] = []
    for item in split_controllers(text) if isinstance(text, str) else list(text):
        label, _, name = item.partition("=") if "=" in item.split(":")[0] else ("", "", item)
        if is_policy(name):
            prefix, _, pattern = name.partition(":")
            paths = expand_paths(pattern)
            if not paths:
                raise ControllerNameError(f"--controllers: {name!r} matches no run directory or model file")
            specs.append(BoardRow(label or name, tuple(f"{prefix}:{p}" for p in paths), learned=True))
        elif is_builtin(name) or is_external(name):
            specs.append(BoardRow(label or name, (name,)))
        else:
            hint = " (a path with a comma must be double-quoted)" if specs and specs[-1].learned else ""
            raise ControllerNameError(
                f"--controllers: expected names from {list(controller_names())} (optionally LABEL=NAME), got {item!r}{hint}"
            )
    if not specs:
        raise ControllerNameError("--controllers: expected at least one controller")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise ControllerNameError(f"--controllers: labels must be unique, got {labels}")
    return specs


@dataclass
class SuiteResult:
    suite: Suite
    records: list[dict[str, Any]] = field(default_factory=list)
    examples: dict[str, EpisodeRecord] = field(default_factory=dict)  # label -> first episode, first run
    wall_s: float = 0.0


def run_suite(suite: Suite, specs: list[BoardRow], verbose: bool = False, batch: bool = True) -> SuiteResult:
    """Every run of every row on every episode of ``suite``; one metrics record each, in the order row, run, episode.

    Each controller run flies the suite's episodes on the native vector env (:func:`run_batch`): all of them as one
    batch (``batch``, the default), or each episode as a batch of one, one after another (the same bits,
    ``tests/test_benchmark.py``). In one batch, a row's runs that fly one pipeline (a contender's training seeds:
    :meth:`~agents.controllers.base.Controller.stacks_with`) share it, up to :data:`STACK_ROWS` rows. A learned
    policy is loaded once per suite (its inputs depend on the prior only, the same for all of a suite's episodes);
    the others are built on each batch from its env (an oracle is handed that batch's truths). The metrics go
    through :func:`agents.benchmark.episodes.episode_metrics`.
    """
    result = SuiteResult(suite)
    start = time.perf_counter()
    for spec in specs:
        flown = _fly_stacked(suite, spec) if batch else _fly_one_at_a_time(suite, spec)
        for run_idx, name in enumerate(spec.runs):
            ctrl_name, records = flown[run_idx]
            for idx, (rec, m) in enumerate(zip(records, batch_metrics(suite, records, ctrl_name), strict=True)):
                m.update(suite=suite.id, controller=spec.label, run=run_idx, run_name=name)
                result.records.append(m)
                if idx == 0 and run_idx == 0:
                    result.examples[spec.label] = rec
        if verbose:
            print(f"  {suite.id}: {spec.label} done, {time.perf_counter() - start:.1f} s", flush=True)
    result.wall_s = time.perf_counter() - start
    return result


STACK_ROWS = 256  # the most rows of one stacked batch (runs x episodes): its per-step records stay within ~0.4 GB


def _fly_stacked(suite: Suite, row: BoardRow) -> list[tuple[str, list[EpisodeRecord]]]:
    """Each run's controller name and records, the suite as one batch; runs that stack share a batch."""
    from agents.controllers import make_controller

    venv, seeds, options = suite_batch(suite)
    n, ctrls = len(seeds), []
    for name in row.runs:
        try:
            ctrls.append(make_controller(name, venv))
        except ControllerError as exc:
            raise SuiteRunError.at(row.label, suite.id, exc.row, exc) from None
    flown: list[Any] = [None] * len(ctrls)
    for group in stack_groups(ctrls, max(1, STACK_ROWS // n)):
        ctrl = ctrls[group[0]] if len(group) == 1 else ctrls[group[0]].stacked([ctrls[i] for i in group])
        batch = (venv, seeds, options) if len(group) == 1 else suite_batch(suite, repeat=len(group))
        try:
            records = run_batch(*batch, ctrl)
        except ControllerError as exc:
            raise SuiteRunError.at(row.label, suite.id, None if exc.row is None else exc.row % n, exc) from None
        for j, i in enumerate(group):
            flown[i] = (ctrls[i].name, records[j * n : (j + 1) * n])
        if len(group) > 1:
            batch[0].close()
    venv.close()
    return flown


def _fly_one_at_a_time(suite: Suite, row: BoardRow) -> list[tuple[str, list[EpisodeRecord]]]:
    """Each run's controller name and records, each episode a batch of one (a policy loaded once)."""
    from agents.controllers import make_controller

    flown = []
    for name in row.runs:
        records, ctrl, cached = [], None, None
        for idx, ep in enumerate(suite.episodes):
            venv, seeds, options = suite_batch(dataclasses.replace(suite, episodes=(ep,)))
            try:
                ctrl = cached or make_controller(name, venv)
                cached = ctrl if is_policy(name) else None
                records += run_batch(venv, seeds, options, ctrl)
            except ControllerError as exc:
                raise SuiteRunError.at(row.label, suite.id, idx, exc) from None
            venv.close()
        flown.append((ctrl.name, records))
    return flown


def stack_groups(ctrls: list[Any], most: int) -> list[list[int]]:
    """The runs' indices in groups of at most ``most`` that stack (:meth:`Controller.stacks_with` the first), in order."""
    groups: list[list[int]] = []
    for i, ctrl in enumerate(ctrls):
        home = next((g for g in groups if len(g) < most and ctrls[g[0]].stacks_with(ctrl)), None)
        if home is None:
            groups.append([i])
        else:
            home.append(i)
    return groups


def suite_batch(suite: Suite, repeat: int = 1) -> tuple[Any, list[int], dict[str, np.ndarray]]:
    """The native batched env holding every episode of ``suite`` as one sub-env (``repeat`` times over, for stacked
    runs), with its seeds and reset options.

    The episodes of a suite share the env id, prior, reference, plant, lag and noise; each sub-env keeps its
    episode's truth (jets, disturbances, faults) and starts from its x(0), x_m(0).
    """
    import sj_gym
    from sj_gym.vector import SyntheticJetVectorEnv

    scenarios = [sj_gym.with_overrides(sj_gym.ENV_IDS[ep.env_id], **ep.overrides) for ep in suite.episodes] * repeat
    first = scenarios[0]
    shared = {k for ep in suite.episodes for k in ep.overrides} - BATCHED_KEYS
    for ep in suite.episodes[1:]:
        if ep.env_id != suite.episodes[0].env_id or any(
            ep.overrides.get(k) != suite.episodes[0].overrides.get(k) for k in shared
        ):
            raise InputError(f"suite {suite.id}: episodes differ in {sorted(shared)} or the env id; they cannot share one batch")
    venv = SyntheticJetVectorEnv(len(scenarios), scenario=first, row_truths=[sc.truth for sc in scenarios])
    options = {"x0": np.stack([sc.x0 for sc in scenarios]), "xm0": np.stack([sc.xm0 for sc in scenarios])}
    seeds = [ep.seed for ep in suite.episodes] * repeat
    venv.reset(seed=seeds, options=options)  # each sub-env holds its episode's truth from now (an oracle reads it)
    return venv, seeds, options


# overrides that may differ between the episodes of one batch (per-sub-env truth and initial states)
BATCHED_KEYS = frozenset({"theta1", "theta2", "k3", "eta", "eta_after", "eta_switch_time", "faults", "x0", "xm0"})


def run_batch(venv: Any, seeds: list[int], options: dict[str, np.ndarray], ctrl: Any) -> list[EpisodeRecord]:
    """One controller on every sub-env of ``venv`` at once, each episode until it ends; one record per sub-env.

    The controller acts on the (N, 16) float32 observations the single env would hand out; a sub-env whose
    episode has ended is no longer stepped (its counters are read at its end).
    """
    obs, _ = venv.reset(seed=seeds, options=options)
    ctrl.reset(seed=None)
    n, steps = venv.num_envs, venv.max_episode_steps
    cols = {k: np.zeros((steps, n, w)) for k, w in (("e", 3), ("v", 6), ("u", 6))}
    rewards, clipped, t = np.zeros((steps, n)), np.zeros((steps, n), bool), np.zeros((steps, n))
    active = np.ones(n, dtype=bool)
    length = np.full(n, steps)
    terminated = np.zeros(n, dtype=bool)
    diagnostics: list[dict[str, Any]] = [{} for _ in range(n)]
    start = time.perf_counter()
    for k in range(steps):
        action = ctrl.act(obs)
        out, r, term, trunc, info = venv.advance(action, active if not active.all() else None)
        obs = out.astype(np.float32)
        for key in cols:
            cols[key][k] = info[key]
        rewards[k], clipped[k], t[k] = r, info["action_clipped"], info["t"]
        ended = (term | trunc) & active
        if ended.any():
            diag = ctrl.diagnostics()
            for i in np.flatnonzero(ended):
                length[i], terminated[i] = k + 1, term[i]
                diagnostics[i] = {key: int(np.asarray(val)[i] if np.ndim(val) else val) for key, val in diag.items()}
            active &= ~ended
            if not active.any():
                break
    wall = (time.perf_counter() - start) / n
    prior, sc = venv.prior, venv.scenario
    records = []
    for i in range(n):
        m = length[i]
        rec = EpisodeRecord(
            t=t[:m, i], e=cols["e"][:m, i], x=np.zeros((0, 3)), xm=np.zeros((0, 3)), v=cols["v"][:m, i], u=cols["u"][:m, i],
            ud=None, rewards=rewards[:m, i], clipped=clipped[:m, i], terminated=bool(terminated[i]), truth=venv.reveal_truth(i),
            dt=sc.dt, wall_s=wall, v_bounds=(prior.v_min, prior.v_max), horizon_s=sc.duration, x_max=sc.x_max,
        )  # fmt: skip
        rec.diagnostics = diagnostics[i]
        records.append(rec)
    return records


def batch_metrics(suite: Suite, records: list[EpisodeRecord], name: str) -> list[dict[str, Any]]:
    """The metrics of :func:`run_batch`'s records, episode by episode (each with its own diagnostics)."""
    return [
        episode_metrics(rec, name, rec.diagnostics, ep.env_id, ep.seed, idx, fault_time=ep.fault_time)
        for idx, (ep, rec) in enumerate(zip(suite.episodes, records, strict=True))
    ]
