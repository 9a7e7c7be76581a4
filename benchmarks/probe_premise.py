"""How the premise (P) of the residual's guarantee fails, measured: the greedy correction delta = rho sign(B^T P e) at
several bounds rho on the paper scenario (100 s), and for each the first time the adaptive inverse's own u_d leaves
the inverse's reach, which array leaves, its estimates and the reach's edges at the start and at that time, the
largest ||e|| and V (Eq. 18 with the truth) before it, and the guarantee's constants (D, V_bar, V(0)) beside them.
Writes benchmarks/results/premise.json (its committed copy: docs/data/bench_premise.json, the contenders page's
generated section). About 30 s.

    python benchmarks/probe_premise.py
"""

from __future__ import annotations

import _common
import numpy as np

RHOS = (0.2, 0.3, 0.5, 1.0)
MEASURES = ["agents/controllers/adaptive_inverse.py", "agents/controllers/residual.py", "sj_gym/dynamics.py", "sj_gym/kernel.py"]


def flight(rho: float, seconds: float = 100.0) -> dict:
    import sj_gym
    from agents.controllers.adaptive_inverse import AdaptiveInverseController
    from agents.controllers.residual import guarantee_constants

    env = sj_gym.make("sj_gym/SyntheticJet-v0").unwrapped
    obs, _ = env.reset(seed=0)
    c = AdaptiveInverseController(env.prior)
    c.reset()
    tr, p = env.reveal_truth(), c.prior
    th1, th2 = tr.eta * tr.theta1, tr.eta * tr.theta2  # a probe may read the truth: V needs it
    P, B = p.design.P, p.plant.B

    def lyapunov() -> float:
        e = env._w[:3] - env._w[3:6]
        return float(e @ P @ e + np.sum((c.theta1 - th1) ** 2) / c.gamma1 + np.sum((c.theta2 - th2) ** 2) / c.gamma2)

    lo0, hi0 = c.reach()
    start = {"theta1": c.theta1.tolist(), "theta2": c.theta2.tolist(), "lo": lo0.tolist(), "hi": hi0.tolist()}
    v0, v_max, e_max, out = lyapunov(), lyapunov(), 0.0, None
    for k in range(round(seconds / p.dt)):
        e = env._w[:3] - env._w[3:6]
        ud = c.desired_control(obs[:3], obs[6], obs[7:13], None)
        lo, hi = c.reach()
        leaving = ~((ud >= lo) & (ud <= hi))
        if leaving.any():
            i = int(np.flatnonzero(leaving)[0])
            out = {"t_s": k * p.dt, "array": i + 1, "edge": "lower" if ud[i] < lo[i] else "upper", "u_d": float(ud[i]),
                   "theta1": float(c.theta1[i]), "theta2": float(c.theta2[i]), "lo": float(lo[i]), "hi": float(hi[i]),
                   "theta1_start": start["theta1"][i], "theta2_start": start["theta2"][i],
                   "lo_start": start["lo"][i], "hi_start": start["hi"][i], "norm_e": float(np.linalg.norm(e))}  # fmt: skip
            break
        obs, _, terminated, _, _ = env.step(c.act(obs, ud_correction=rho * np.sign(B.T @ P @ e)))
        v_max, e_max = max(v_max, lyapunov()), max(e_max, float(np.linalg.norm(env._w[:3] - env._w[3:6])))
        if terminated:
            break
    consts = guarantee_constants(p, rho)
    return {"rho": rho, "exit": out, "V0": v0, "V_max_before_exit": v_max, "max_norm_e_before_exit": e_max,
            "e_bound_from_V_bar": float(np.sqrt(max(v0, consts["v_bar"]) / consts["lam_min_P"])), **consts}  # fmt: skip


def main() -> None:
    import argparse

    _common.parse_args(argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter))
    rows = [flight(rho) for rho in RHOS]
    for r in rows:
        ex = r["exit"]
        print(
            f"rho {r['rho']}: "
            + ("never leaves" if ex is None else f"array {ex['array']} leaves at {ex['t_s']:.2f} s ({ex['edge']} edge)")
        )
    print(_common.save("premise", {"measures": MEASURES, "scenario": "sj_gym/SyntheticJet-v0, seed 0, 100 s", "rows": rows}))


if __name__ == "__main__":
    main()
