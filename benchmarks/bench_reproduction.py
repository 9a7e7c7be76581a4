"""Wall time of the paper reproduction (both paper scenarios, four controllers, 100 s, dt = 0.01 s),
against scipy solve_ivp integrating the same continuous-time closed loop (adaptive inverse, Eqs. 6-26).

Usage: python benchmarks/bench_reproduction.py
"""

from __future__ import annotations

import time

import _common
import numpy as np
from scipy.integrate import solve_ivp

import sj_gym
from agents.benchmark.episodes import run_episode
from agents.controllers import make_controller

MEASURES = [
    "agents/controllers/adaptive_inverse.py",
    "sj_gym/env.py",
    "sj_gym/kernel.py",
]  # the paths this benchmark measures: its result is stale once one changes

CONTROLLERS = ("adaptive-inverse", "fixed-inverse", "baseline-inverse", "perfect-inverse")
IDS = ("sj_gym/SyntheticJet-v0", "sj_gym/SyntheticJetDisturbed-v0")


def reproduction() -> tuple[float, dict[str, dict[str, float]]]:
    start = time.perf_counter()
    ise: dict[str, dict[str, float]] = {}
    for env_id in IDS:
        env = sj_gym.make(env_id)
        for name in CONTROLLERS:
            rec = run_episode(env, make_controller(name, env), seed=0)
            ise.setdefault(env_id, {})[name] = float((rec.e**2).sum() * rec.dt)
    return time.perf_counter() - start, ise


def continuous_adaptive(env_id: str) -> float:
    """The adaptive closed loop as one ODE, solved by solve_ivp (RK45, rtol 1e-8) over 100 s."""
    env = sj_gym.make(env_id).unwrapped
    env.reset(seed=0)
    tr, prior, ref = env.reveal_truth(), env.prior, env.scenario.reference
    A, B, Am, Bk2 = tr.plant.A, tr.plant.B, prior.reference_model, prior.Bk2
    K1, k2, PB = prior.design.K1, prior.design.k2, prior.plant.B.T @ prior.design.P
    dist = prior.disturbance_model

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, xm, th1, th2, k3 = y[:3], y[3:6], y[6:12], y[12:18], y[18:24]
        r, d = float(ref(t)), np.sin(prior.omega * t)
        ud = -K1 @ x + k2 * r - (k3 * d if dist else 0.0)
        u = tr.eta * (tr.theta2 - tr.theta1 * (th2 - ud) / th1)
        ePb = PB @ (x - xm)
        return np.concatenate(
            [
                A @ x + B @ u + B @ (tr.k3 * d),
                Am @ xm + Bk2 * r,
                -prior.gamma1 * ePb * (th2 - ud) / th1,
                prior.gamma2 * ePb,
                (prior.gamma3 * ePb * d) if dist else np.zeros(6),
            ]
        )

    y0 = np.concatenate([env.scenario.x0, env.scenario.xm0, prior.theta1_init, prior.theta2_init, prior.k3_init])
    start = time.perf_counter()
    solve_ivp(rhs, (0.0, 100.0), y0, method="RK45", rtol=1e-8, atol=1e-10)
    return time.perf_counter() - start


def main() -> None:
    wall, ise = reproduction()
    ivp = {env_id: continuous_adaptive(env_id) for env_id in IDS}
    per_run = wall / (len(IDS) * len(CONTROLLERS))
    rows = [["reproduction: 2 scenarios x 4 controllers x 100 s", wall], ["  per closed-loop run (sj_gym, dt = 0.01)", per_run]]
    rows += [[f"  solve_ivp adaptive closed loop, {env_id.split('/')[1]}", t] for env_id, t in ivp.items()]
    print(_common.table(rows, ["what", "wall s"]))
    ratio = np.mean(list(ivp.values())) / per_run
    print(
        f"one sj_gym closed-loop run is {ratio:.1f}x faster than solve_ivp on the same closed loop (issue target: all 8 runs <= 5 s)"
    )
    for env_id, row in ise.items():
        print(env_id, {k: round(v, 4) for k, v in row.items()})
    _common.save(
        "reproduction", {"wall_s": wall, "per_run_s": per_run, "solve_ivp_s": ivp, "speedup_vs_solve_ivp": ratio, "ise": ise}
    )


if __name__ == "__main__":
    main()
