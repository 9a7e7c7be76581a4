"""Every pinned number recomputed as other CPU families would compute it: the spread the tests' tolerances rest on.

Under each of sj_gym.numeric_env.EMULATIONS (a subprocess with those variables) it recomputes the adaptive inverse's
shipped records on every suite and every committed policy's paper ISE, and writes the largest relative deviation
from the shipped numbers per suite and per policy, and whether that family's libm fingerprint is the pinned one, to
docs/data/cross_cpu_spread.json (read by agents.benchmark.cross_cpu.tolerance). About 5 minutes on 2 cores.

    python benchmarks/bench_cross_cpu.py
    python benchmarks/bench_cross_cpu.py --policies ppo/SyntheticJet-v0_4,...   # newly committed folders only: their
                                                                               # spread is added, the rest is kept
"""

from __future__ import annotations

import time

import _common  # noqa: F401  (the repository on sys.path)

from agents.benchmark import cross_cpu, shipped_scores
from agents.files import atomic_write_json
from sj_gym.numeric_env import EMULATIONS, numeric_environment
from sj_gym.suites import SUITES

MEASURES = [
    "sj_gym/portable.py",
    "sj_gym/kernel.py",
    "agents/learning/forward.py",
    "agents/controllers/adaptive_inverse.py",
]  # the paths this benchmark measures: its result is stale once one changes


def deviation(got: dict, shipped: dict) -> dict:
    """How far recomputed numbers are from the shipped ones: bit for bit or not, the largest relative deviation per
    group (suite or policy folder) and overall, per kind, and how many numbers."""
    return {
        "bit_for_bit": all(got[k] == shipped[k] for k in cross_cpu.KINDS),
        "max_relative": {k: cross_cpu.spread_of(got[k], shipped[k]) for k in cross_cpu.KINDS},
        "max_relative_overall": {k: cross_cpu.max_relative(got[k], shipped[k]) for k in cross_cpu.KINDS},
        "numbers": {k: len(shipped[k]) for k in cross_cpu.KINDS},
    }


def main() -> None:
    import argparse

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", default="", help="comma-separated policy folders (under policies/) to add")
    p.add_argument("--here", action="store_true", help="this real machine, no emulation: recorded under 'machines'")
    args = p.parse_args()
    if args.policies:
        return add_policies(args.policies.split(","))
    if args.here:
        return add_machine()
    suites, policies = list(SUITES), cross_cpu.committed_policies()
    shipped = cross_cpu.recorded(suites, policies)
    pinned = shipped_scores.pinned_environment()["libm_fingerprint"]
    out = {"pinned_libm_fingerprint": pinned, "measured_on": numeric_environment(), "emulations": {}}
    for name, variables in EMULATIONS.items():
        t0 = time.perf_counter()
        got = cross_cpu.fresh_under(variables, suites, policies)
        out["emulations"][name] = {
            "variables": variables,
            "libm_fingerprint": got["libm_fingerprint"],
            **deviation(got, shipped),
            "wall_s": time.perf_counter() - t0,
        }
        print(name, out["emulations"][name]["max_relative_overall"], out["emulations"][name]["bit_for_bit"], flush=True)
    atomic_write_json(cross_cpu.SPREAD, out)
    print(cross_cpu.SPREAD)


def add_policies(policies: list[str]) -> None:
    """Measure the spread of newly committed policy folders under every emulation and add it to the file (each entry
    records where it was measured: the folders' own recording machine, ``measured_on_added``); the entries of folders
    no longer committed are dropped."""
    import json

    committed = set(cross_cpu.committed_policies())
    unknown = sorted(set(policies) - committed)
    if unknown:
        raise SystemExit(f"--policies: expected committed folders with a paper_ise.json, got {unknown}")
    shipped = cross_cpu.recorded([], policies)
    out = json.loads(cross_cpu.SPREAD.read_text())
    for entry in out["emulations"].values():
        entry["max_relative"]["policies"] = {g: v for g, v in entry["max_relative"]["policies"].items() if g in committed}
    out["measured_on_added"] = {g: v for g, v in out.get("measured_on_added", {}).items() if g in committed}
    for name, variables in EMULATIONS.items():
        got = cross_cpu.fresh_under(variables, [], policies)
        entry = out["emulations"][name]
        entry["max_relative"]["policies"].update(cross_cpu.spread_of(got["policies"], shipped["policies"]))
        print(name, {g: entry["max_relative"]["policies"][g] for g in policies}, flush=True)
    out.setdefault("measured_on_added", {}).update({g: numeric_environment() for g in policies})
    atomic_write_json(cross_cpu.SPREAD, out)
    print(cross_cpu.SPREAD)


def add_machine() -> None:
    """Every pinned number recomputed on this real machine (its own libm, no emulation variable), recorded under
    ``machines`` by its libm fingerprint beside the emulations: whether a fingerprint other than the pinned one parts
    the numbers is measured, not inferred from the fingerprint."""
    import json

    from sj_gym.numeric_env import libm_fingerprint

    suites, policies = list(SUITES), cross_cpu.committed_policies()
    shipped = cross_cpu.recorded(suites, policies)
    t0 = time.perf_counter()
    got = cross_cpu.fresh(suites, policies)
    out = json.loads(cross_cpu.SPREAD.read_text())
    out.setdefault("machines", {})[libm_fingerprint()] = {
        "cpu": _common.machine()["cpu"],
        "date": time.strftime("%Y-%m-%d"),
        "commit": _common.commit(),
        "numeric_environment": numeric_environment(),
        **deviation(got, shipped),
        "wall_s": time.perf_counter() - t0,
    }
    print(libm_fingerprint(), out["machines"][libm_fingerprint()]["max_relative_overall"], flush=True)
    atomic_write_json(cross_cpu.SPREAD, out)


if __name__ == "__main__":
    main()
