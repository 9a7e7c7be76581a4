"""The step kernel against another checkout's, in one process: the same scenario, rows and actions, interleaved rounds.

For a change to sj_gym/kernel.py: time per step of this checkout's Simulator and of a baseline's (a git worktree of
the commit before, e.g. ``git worktree add /tmp/base HEAD~1``), medians of alternating rounds, and whether both give
the same bits. Usage: python benchmarks/bench_kernel_ab.py --baseline /tmp/base [--rounds 9]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import _common
import numpy as np

import sj_gym
from sj_gym import kernel
from sj_gym.model import GYRO_NOISE_SIGMA, JET_LAG_TAU, Fault

MEASURES = ["sj_gym/kernel.py"]  # the paths this benchmark measures: its result is stale once one changes

FAULTS = [Fault("loss", 0, 0.0, value=0.5), Fault("drift", 2, 0.0, theta1_rate=0.01), Fault("stuck", 5, 0.0)]
CASES = {
    "off": {},
    "sensor_noise": {"sensor_noise": GYRO_NOISE_SIGMA},
    "all three": {"sensor_noise": GYRO_NOISE_SIGMA, "actuator_lag": JET_LAG_TAU, "faults": FAULTS},
}


def load_baseline(checkout: Path):  # noqa: ANN201
    spec = importlib.util.spec_from_file_location("baseline_kernel", checkout / "sj_gym" / "kernel.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # (numba's cache finds its functions by their module's name)
    spec.loader.exec_module(mod)  # (its dynamics and model: this checkout's, so the step maps are the same)
    return mod


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--baseline", type=Path, required=True)
    p.add_argument("--rounds", type=int, default=9)
    args = p.parse_args()
    base = load_baseline(args.baseline)
    rows, out = [], {}
    for n in (1, 1024, 16384):
        for case, kw in CASES.items():
            sc = sj_gym.make("sj_gym/SyntheticJet-v0", **kw).unwrapped._scenario
            sims = {}
            for name, mod in (("baseline", base), ("this", kernel)):
                sim = mod.Simulator(sc, n)
                sim.set_rows(np.arange(n), sc.truth, np.concatenate([sc.x0, sc.xm0]), 0, keys=np.arange(n))
                sims[name] = sim
            a = np.full((n, 6), 0.1)
            steps = max(20, int(2e5 // n)) if n > 1 else 5000
            times: dict[str, list[float]] = {"baseline": [], "this": []}
            for r in range(args.rounds):
                for name in ("baseline", "this") if r % 2 else ("this", "baseline"):
                    sim = sims[name]
                    sim.ik[:, 0] = 0  # every round from the start of the table
                    sim._k_bound = 0
                    sim.step(a)
                    t = time.perf_counter()
                    for _ in range(steps):
                        sim.step(a)
                    times[name].append((time.perf_counter() - t) / steps)
            b, t = statistics.median(times["baseline"]), statistics.median(times["this"])
            same = bool(
                np.array_equal(sims["baseline"].obs, sims["this"].obs) and np.array_equal(sims["baseline"].res, sims["this"].res)
            )
            rows.append([n, case, b * 1e6, t * 1e6, t / b, same])
            out[f"{n}/{case}"] = {"baseline_us": b * 1e6, "this_us": t * 1e6, "ratio": t / b, "same_bits": same}
    print(_common.table(rows, ["N", "realism", "baseline us/step", "this us/step", "this / baseline", "same bits"]))
    _common.save("kernel_ab", {"baseline": str(args.baseline), "us_per_step": out})


if __name__ == "__main__":
    main()
