"""Roll out controllers on seeded episodes and compute the metrics every comparison uses.

The harness (not the controllers) may read the env's truth, to plot estimates against it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.controllers.base import Controller

AXES = ("roll", "pitch", "yaw")


@dataclass
class EpisodeRecord:
    """Per-step arrays of one episode (``n`` steps; ``t`` at each step's end)."""

    t: np.ndarray
    e: np.ndarray  # (n, 3) deg/s
    x: np.ndarray  # (n, 3)
    xm: np.ndarray  # (n, 3)
    v: np.ndarray  # (n, 6) applied signals
    u: np.ndarray  # (n, 6) true deflections, deg
    ud: np.ndarray | None  # (n, 6) desired deflections, where the controller forms them
    rewards: np.ndarray
    clipped: np.ndarray
    terminated: bool
    estimates: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (n, 6) after each step
    truth: Any = None
    dt: float = 0.01
    wall_s: float = 0.0
    v_bounds: tuple[float, float] = (1.0, 10.0)  # the env's (v_min, v_max)
    horizon_s: float = 100.0  # the scenario's duration (what a terminated episode did not fly)
    x_max: float = 10.0  # the safe envelope, deg/s


def run_episode(env: Any, controller: Controller, seed: int, record_estimates: bool = True) -> EpisodeRecord:
    """One episode of ``controller`` on ``env`` from ``reset(seed=seed)`` until terminated or truncated."""
    obs, _ = env.reset(seed=seed)
    controller.reset(seed=seed)
    base = env.unwrapped
    cols: dict[str, list[Any]] = {k: [] for k in ("t", "e", "x", "xm", "v", "u", "ud", "r", "c")}
    est: dict[str, list[np.ndarray]] = {}
    start = time.perf_counter()
    terminated = truncated = False
    while not (terminated or truncated):
        action = controller.act(obs)
        ud = controller.desired_deflection()
        if ud is not None:
            cols["ud"].append(ud)
        obs, reward, terminated, truncated, info = env.step(action)
        cols["t"].append(info["t"])
        cols["e"].append(info["e"])
        cols["x"].append(obs[0:3])
        cols["xm"].append(obs[3:6])
        cols["v"].append(info["v"])
        cols["u"].append(info["u"])
        cols["r"].append(reward)
        cols["c"].append(info["action_clipped"])
        if record_estimates:
            for k, val in controller.estimates().items():
                est.setdefault(k, []).append(val)
    wall = time.perf_counter() - start
    return EpisodeRecord(
        t=np.array(cols["t"]),
        e=np.array(cols["e"]),
        x=np.array(cols["x"], dtype=np.float64),
        xm=np.array(cols["xm"], dtype=np.float64),
        v=np.array(cols["v"]),
        u=np.array(cols["u"]),
        ud=np.array(cols["ud"]) if cols["ud"] else None,
        rewards=np.array(cols["r"]),
        clipped=np.array(cols["c"]),
        terminated=bool(terminated),
        estimates={k: np.array(v) for k, v in est.items()},
        truth=base.reveal_truth(),
        dt=base.scenario.dt,
        wall_s=wall,
        v_bounds=(base.prior.v_min, base.prior.v_max),
        horizon_s=base.scenario.duration,
        x_max=base.scenario.x_max,
    )


RECOVERY_BAND = 0.05  # deg/s: after a fault, recovered once every |e_i| stays within this band
TRANSIENT_S = 10.0  # s: the initial transient, and the steady-state window at the end


def _rms(e: np.ndarray) -> list[float]:
    return np.sqrt(np.mean(e**2, axis=0)).tolist() if len(e) else [0.0] * 3


def _smoothness(y: np.ndarray, dt: float) -> float:
    """Mean |dy/dt| over steps and arrays (finite differences of the held values)."""
    return float(np.abs(np.diff(y, axis=0)).mean() / dt) if len(y) > 1 else 0.0


def recovery_time(t: np.ndarray, e: np.ndarray, fault_time: float, band: float = RECOVERY_BAND) -> float | None:
    """Seconds from ``fault_time`` until every |e_i| is within ``band`` and stays there; None if it never settles.

    0 when the error never leaves the band after the fault.
    """
    after = t > fault_time
    outside = np.flatnonzero(after & (np.abs(e).max(axis=1) > band))
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last] - fault_time)


def episode_metrics(
    rec: EpisodeRecord,
    name: str,
    diagnostics: Mapping[str, Any],
    env_id: str,
    seed: int,
    episode: int,
    fault_time: float | None = None,
) -> dict[str, Any]:
    """The metrics.json record of one episode (schema in the README) flown by controller ``name``, with that episode's
    ``diagnostics`` (the controller's, or one row's of a batch). Every number is finite."""
    dt = rec.dt
    n_tr = min(len(rec.e), max(1, round(TRANSIENT_S / dt)))
    sq = (rec.e**2).sum(axis=1)
    lo, hi = rec.v_bounds
    at_bound = (np.abs(rec.v - lo) <= 1e-9 * lo) | (np.abs(rec.v - hi) <= 1e-9 * hi)
    out: dict[str, Any] = {
        "controller": name,
        "env_id": env_id,
        "seed": seed,
        "episode": episode,
        "steps": len(rec.t),
        "duration_s": float(rec.t[-1]) if len(rec.t) else 0.0,
        "terminated": rec.terminated,
        "return": float(rec.rewards.sum()),
        "ise": float(sq.sum() * dt),
        "ise_transient": float(sq[:n_tr].sum() * dt),
        "ise_rest": float(sq[n_tr:].sum() * dt),
        "rms_error": dict(zip(AXES, _rms(rec.e), strict=True)),
        "rms_error_last_10s": dict(zip(AXES, _rms(rec.e[-n_tr:]), strict=True)),
        "rms_norm_last_10s": float(np.sqrt(sq[-n_tr:].mean())) if len(sq) else 0.0,
        "max_abs_error": float(np.abs(rec.e).max()) if len(rec.e) else 0.0,
        "control_effort": float((rec.u**2).sum() * dt),
        "smoothness_u": _smoothness(rec.u, dt),
        "smoothness_v": _smoothness(rec.v, dt),
        "saturated_steps": int(at_bound.sum()),
        "clipped_fraction": float(rec.clipped.mean()) if len(rec.clipped) else 0.0,
        "wall_s": rec.wall_s,
    }
    # A terminated episode is charged for what it did not fly: ||e||^2 = 3 x_max^2 (the envelope) per second.
    t_end = float(rec.t[-1]) if len(rec.t) else 0.0
    rate = 3.0 * rec.x_max**2 if rec.terminated else 0.0
    out["ise_charged"] = out["ise"] + rate * max(rec.horizon_s - t_end, 0.0)
    out["rms_norm_last_10s_charged"] = float(np.sqrt(3.0) * rec.x_max) if rec.terminated else out["rms_norm_last_10s"]
    if fault_time is not None:
        rt = recovery_time(rec.t, rec.e, fault_time)
        out["fault_time_s"] = float(fault_time)
        out["recovery_time_s"] = rt if not rec.terminated else None  # None (null): not back within the band by the end
        out["recovered"] = out["recovery_time_s"] is not None
        out["ise_after_fault"] = float(sq[rec.t > fault_time].sum() * dt)
        out["ise_after_fault_charged"] = out["ise_after_fault"] + rate * max(rec.horizon_s - max(t_end, fault_time), 0.0)
    diag = {k: int(v) for k, v in diagnostics.items()}
    exit_step = diag.pop("reach_exit_step", None)
    out.update(diag)
    if exit_step is not None:  # a controller with a reach: premise (P), the first time its own u_d left it (None: never)
        out["reach_exit_s"] = None if exit_step < 0 else float(exit_step * dt)
    out["final_estimates"] = {k: v[-1].tolist() for k, v in rec.estimates.items()}
    check_finite(out)
    return out


def check_finite(record: Any, path: str = "metrics") -> None:
    """Raise if any number in a (nested) metrics record is NaN or infinite: such a file is never written."""
    if isinstance(record, dict):
        for k, v in record.items():
            check_finite(v, f"{path}.{k}")
    elif isinstance(record, (list, tuple)):
        for i, v in enumerate(record):
            check_finite(v, f"{path}[{i}]")
    elif isinstance(record, float) and not np.isfinite(record):
        raise ValueError(f"{path}: expected a finite number, got {record}")
