"""Pinned numbers recomputed, and compared with what is shipped: how far another CPU family moves them.

Two kinds of pinned numbers: the adaptive inverse's shipped records on every suite (:mod:`agents.benchmark.shipped_scores`) and
every committed policy's recorded paper ISE (``policies/*/*/paper_ise.json``). :func:`fresh` recomputes them here;
run under one of :data:`sj_gym.numeric_env.EMULATIONS` (``python -m agents.benchmark.cross_cpu``, as a subprocess with those
variables) it computes them as that CPU family would. :func:`tolerance` is what a test may allow on this machine:
0 where libm's fingerprint is the pinned one (bit for bit), what a real machine with this fingerprint measured
(``machines``), else the emulations' spread (``benchmarks/bench_cross_cpu.py`` writes
``docs/data/cross_cpu_spread.json``, per suite and per policy) times :data:`MARGIN`, and never :data:`LIMIT` or more.
The spread is large where the closed loop is chaotic: the noisy suites' gyro noise is drawn with libm's log, sin and
cos, so a CPU with another libm flies other noise bits, and under heavy noise and saturation the episodes part (of
the 25 suites only ``ood-noise-3`` does, under the x86-64-v2 emulation): such a group is compared by its statistics
(:func:`stable_statistics`), and the test says so.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from agents.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
POLICIES = ROOT / "policies"
SPREAD = ROOT / "docs" / "data" / "cross_cpu_spread.json"
KINDS = ("references", "policies")  # "references": the shipped scores (agents.benchmark.shipped_scores); the key of the
# committed docs/data/cross_cpu_spread.json, kept so that file still reads
MARGIN = 10.0  # the measured spread is one emulated family's: allow ten times it on a family not measured


def committed_policies() -> list[str]:
    return sorted(str(p.parent.relative_to(POLICIES)) for p in POLICIES.glob("*/*/paper_ise.json"))


def _numbers(records: list[dict[str, Any]], name: str) -> dict[str, float]:
    return {
        f"{name}[{i}].{k}": float(v)
        for i, r in enumerate(records)
        for k, v in r.items()
        if isinstance(v, (int, float)) and not isinstance(v, bool)
    }


def recorded(suites: list[str], policies: list[str]) -> dict[str, dict[str, float]]:
    """The shipped numbers."""
    from agents.benchmark import shipped_scores

    refs: dict[str, float] = {}
    for name in suites:
        refs.update(_numbers(shipped_scores.load(name), name))
    pols = {f: float(json.loads((POLICIES / f / "paper_ise.json").read_text())["ise"]) for f in policies}
    return {"references": refs, "policies": pols}


def fresh(suites: list[str], policies: list[str]) -> dict[str, dict[str, float]]:
    """The same numbers computed now, on this machine."""
    import sj_gym
    from agents.benchmark import shipped_scores
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller

    refs: dict[str, float] = {}
    for name in suites:
        refs.update(_numbers(shipped_scores.compute(name), name))
    env = sj_gym.make("sj_gym/SyntheticJet-v0")
    pols = {}
    for f in policies:
        rec = run_episode(env, make_controller(f"policy:{POLICIES / f}", env), seed=0, record_estimates=False)
        pols[f] = float((rec.e**2).sum() * rec.dt)
    return {"references": refs, "policies": pols}


def fresh_under(emulation: dict[str, str], suites: list[str], policies: list[str], timeout: float = 1200) -> dict[str, Any]:
    """:func:`fresh` in a subprocess with ``emulation``'s variables, with that process's libm fingerprint."""
    env = {**os.environ, **emulation}
    cmd = [sys.executable, "-m", "agents.benchmark.cross_cpu", ",".join(suites), ",".join(policies)]
    out = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed under {emulation}:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def max_relative(a: dict[str, float], b: dict[str, float]) -> float:
    """The largest |a - b| / max(|b|, 1e-300) over the keys of ``b`` (which ``a`` must have)."""
    if set(a) != set(b):
        raise InputError(f"cross_cpu: expected the same numbers, got {sorted(set(a) ^ set(b))[:5]} on one side only")
    return max((abs(a[k] - b[k]) / max(abs(b[k]), 1e-300) for k in b), default=0.0)


def by_group(numbers: dict[str, float]) -> dict[str, list[str]]:
    """The keys of ``numbers`` by suite (``paper[3].ise`` -> ``paper``) or policy folder."""
    out: dict[str, list[str]] = {}
    for k in numbers:
        out.setdefault(k.split("[", 1)[0], []).append(k)
    return out


def spread_of(got: dict[str, float], shipped: dict[str, float]) -> dict[str, float]:
    """The largest relative deviation per suite (or per policy folder)."""
    return {g: max_relative({k: got[k] for k in keys}, {k: shipped[k] for k in keys}) for g, keys in by_group(shipped).items()}


LIMIT = 0.05  # no check allows this much or more: a group whose spread would need it has parted (tolerance None)


def tolerance(kind: str, pinned_fingerprint: str, group: str) -> float | None:
    """The relative tolerance a test allows here for ``kind``'s numbers of ``group`` (a suite, or a policy folder):

    - 0 on the pinned libm (bit for bit);
    - on a libm measured on a real machine (``machines`` in the spread file, keyed by fingerprint): :data:`MARGIN`
      times what that machine measured (0 where it reproduced every number bit for bit);
    - else :data:`MARGIN` times the largest deviation the emulations measured for the group;
    - None where that would be :data:`LIMIT` or more: the group's episodes have parted (another libm flies other noise
      bits, and under heavy noise and saturation the closed loop is chaotic), so its numbers are not compared one by
      one; the caller compares what is stable (:func:`stable_statistics`) and says so."""
    from sj_gym.numeric_env import libm_fingerprint

    if kind not in KINDS:
        raise InputError(f"tolerance: expected a kind from {KINDS}, got {kind!r}")
    here = libm_fingerprint()
    if here == pinned_fingerprint:
        return 0.0
    spread = json.loads(SPREAD.read_text())
    measured = spread.get("machines", {}).get(here)
    sources = [measured] if measured is not None else list(spread["emulations"].values())
    if not all(group in e["max_relative"][kind] for e in sources):
        raise InputError(f"tolerance: no measured spread for {kind} {group!r}: rerun python benchmarks/bench_cross_cpu.py")
    tol = MARGIN * max(e["max_relative"][kind][group] for e in sources)
    return tol if tol < LIMIT else None


def stable_statistics(
    shipped: list[dict[str, Any]], got: list[dict[str, Any]], fraction: float = 0.25
) -> dict[str, tuple[float, float, float]]:
    """For a parted group: per metric (ISE charged, effort, jet rate), the shipped IQM, the fresh IQM and the allowed
    difference, ``fraction`` of the shipped IQM's 95 % bootstrap CI width (the board's seed): the statistic a
    leaderboard reports must agree to well inside its own uncertainty, though single episodes part."""
    import numpy as np

    from agents.benchmark.statistics import iqm_ci

    out = {}
    for metric in ("ise_charged", "control_effort", "smoothness_u"):
        a = np.array([[r[metric] for r in shipped]])
        b = np.array([[r[metric] for r in got]])
        ci = iqm_ci(a)
        out[metric] = (ci["iqm"], float(iqm_ci(b)["iqm"]), fraction * (ci["ci_high"] - ci["ci_low"]))
    return out


def close(a: float, b: float, rel_tol: float) -> bool:
    return a == b if rel_tol == 0 else math.isclose(a, b, rel_tol=rel_tol, abs_tol=1e-300)


if __name__ == "__main__":
    from sj_gym.numeric_env import libm_fingerprint

    suites, policies = (arg.split(",") if arg else [] for arg in sys.argv[1:3])
    print(json.dumps({"libm_fingerprint": libm_fingerprint(), **fresh(suites, policies)}))
