"""Tuning the adaptive inverse's gains by gradient: descent on (log gamma_1..3, log q_1..3) through the
differentiable closed loop, beside the random search of :mod:`agents.benchmark.gain_search` (its episodes, its
objective, its box).

The closed loop is the JAX twin (:mod:`sj_gym.functional`) flown by the paper's controller as pure functions
(:mod:`agents.controllers.functional`), each validation episode of each condition one row of a ``vmap``, 100 s in
one ``lax.scan``; ``jax.value_and_grad`` of the search's objective (the worst condition's geometric-mean ISE ratio to
the paper's gains, plus ``PENALTY`` per unit of effort or smoothness ratio above 1 and per episode out of the
envelope) reaches the gains through Eqs. 14-16 and 26 and ``P``, which solves Eq. 15 for ``Q = diag(q)`` inside the
program (a Kronecker solve, differentiable). Float64 throughout (``jax.enable_x64`` inside :func:`descend`). What the gradient sees differs from what the search scores in two
named ways only: the actions stay float64 (the numpy controller hands the env float32 ones: a smooth map for the
gradient), and the gyro noise of ``noisy-sensors`` is JAX's stream, fixed per episode (common random numbers across
iterations; the numba env's stream is another draw of the same noise). A count of episodes out has gradient 0.

The proof's premises hold by construction, as :mod:`agents.controllers.tuned` states them: the gains are
``exp(z)`` (> 0) and ``Q = diag(exp(z_q))`` (> 0); A_m, K1 and k2 are not touched. Adam (optax, its step
decayed by a cosine schedule) on ``z``, each step projected back onto the search's log box (``gain_search.RANGES``);
where the loop's sensitivity overflows (a stiff gain set: the gradient is not finite) the descent steps halfway
back to its last good point; the iterate kept is the lowest objective the descent saw (validation episodes only, as the search's). It is then scored exactly as the search scores a trial: the
numba env, :func:`agents.benchmark.gain_search.fly`, the same episodes, so the two objectives compare directly.

``python -m agents.benchmark.gain_gradient --out benchmarks/results/gain_gradient.json``; ``benchmarks/
bench_gain_tuning.py`` runs it and the 120-trial search in one run, on one machine (the docs' comparison).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from agents.benchmark import gain_search
from agents.benchmark.gain_search import CONDITIONS, N_EPISODES, PENALTY, RANGES, objective, paired_ratios

MAX_BACKTRACKS = 30  # halvings toward the last good point before the descent gives up
DECAY = 0.1  # the step size's cosine decay: from lr to DECAY x lr over the steps (settles on the constraint's edge)
NAMES = ("gamma1", "gamma2", "gamma3", "q1", "q2", "q3")  # the coordinates of z = log(gains)
PAPER = (20.0, 4.0, 1.0, 10.0, 10.0, 10.0)  # the paper's gains and Q (Sec. VII): the descent's start
LOW = np.log([RANGES["gamma1"][0], RANGES["gamma2"][0], RANGES["gamma3"][0], *[RANGES["q"][0]] * 3])
HIGH = np.log([RANGES["gamma1"][1], RANGES["gamma2"][1], RANGES["gamma3"][1], *[RANGES["q"][1]] * 3])


def gains_of(z: Any) -> dict[str, Any]:
    """The gains a point ``z`` names, as :class:`agents.controllers.tuned.TunedAdaptiveInverseController` takes them."""
    g = np.exp(np.asarray(z, dtype=np.float64))
    return {"gamma1": float(g[0]), "gamma2": float(g[1]), "gamma3": float(g[2]), "q": [float(v) for v in g[3:]]}


def lyapunov(am: Any, q: Any) -> Any:
    """P solving Eq. 15, ``P A_m + A_m^T P = -diag(q)``, as one linear solve (differentiable in q)."""
    import jax.numpy as jnp

    n = am.shape[0]
    eye = jnp.eye(n, dtype=am.dtype)
    lhs = jnp.kron(am.T, eye) + jnp.kron(eye, am.T)  # vec(A^T P) + vec(P A) for row-major vec
    P = jnp.linalg.solve(lhs, -jnp.diag(q).reshape(-1)).reshape(n, n)
    return 0.5 * (P + P.T)


class ClosedLoop:
    """Suites of episodes (by default the search's: ``n`` validation episodes of each of ``conditions``) as twin
    params stacked per suite, with the controller's design; :meth:`metrics` flies them at a point z."""

    def __init__(
        self,
        n: int = N_EPISODES,
        conditions: tuple[str, ...] = CONDITIONS,
        noise_seed: int = 0,
        suites: dict[str, Any] | None = None,
    ) -> None:
        import jax
        import jax.numpy as jnp

        from agents.benchmark.gain_search import _conditions
        from agents.benchmark.runner import suite_batch
        from agents.controllers import functional as ctrl
        from sj_gym import functional

        if not jax.config.jax_enable_x64:
            raise RuntimeError(
                "gain_gradient: expected float64 (inside `with jax.enable_x64(True)`: the closed loop as the numba env)"
            )
        suites = suites if suites is not None else {c: _conditions(n)[c] for c in conditions}
        self.conditions, self.batches = tuple(suites), []
        for c, suite in enumerate(suites.values()):
            venv, _, _ = suite_batch(suite)  # the prior the search's controller is built from
            prior = venv.prior
            venv.close()
            made = [functional.make(ep.env_id, **ep.overrides) for ep in suite.episodes]
            env = made[0][0]
            params = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *[p for _, p in made])
            keys = jax.random.split(jax.random.fold_in(jax.random.key(noise_seed), c), len(made))
            design = (jnp.asarray(prior.reference_model), jnp.asarray(prior.plant.B))
            self.batches.append((env, params, keys, ctrl.inverse_params(prior), design))

    def metrics(self, z: Any, cast: bool = False) -> dict[str, dict[str, Any]]:
        """Per condition, per episode: ISE (charged for a termination, as the benchmark's ``ise_charged``), effort,
        smoothness (the benchmark's ``smoothness_u``) and whether it left the envelope, at gains ``exp(z)``.
        ``cast``: hand the env float32 actions, as the numpy controller does (the cross-check with the numba env)."""
        import jax
        import jax.numpy as jnp

        out = {}
        for name, (env, params, keys, ip, (am, B)) in zip(self.conditions, self.batches, strict=True):
            g = jnp.exp(z)
            P = lyapunov(am, g[3:])
            ip = ip.replace(gamma1=g[0], gamma2=g[1], gamma3=g[2], PBT=(B.T @ P).T)
            out[name] = jax.vmap(lambda p, k, ip=ip, env=env: _episode(env, p, k, ip, cast))(params, keys)
        return out


def _episode(env: Any, params: Any, key: Any, ip: Any, cast: bool) -> dict[str, Any]:
    """One episode's metrics under the controller ``ip``, flown to the end in one scan (frozen once out)."""
    import jax
    import jax.numpy as jnp

    from agents.controllers import functional as ctrl

    dt, steps = params.dt, params.max_steps_in_episode
    k_reset, key = jax.random.split(key)
    obs, es = env.reset_env(k_reset, params)
    zero = jnp.zeros(())
    carry0 = (es, ctrl.init(ip), obs, jnp.array(True), jnp.zeros(ip.K1T.shape[1]), zero, zero, zero, jnp.array(0))

    def step(carry: tuple, k: Any) -> tuple[tuple, None]:
        es, cs, obs, alive, u_prev, ise, effort, jet, n = carry
        a, cs1 = ctrl.act(ip, cs, obs, cast=cast)
        obs1, es1, _, _, info = env.step_env(jax.random.fold_in(key, k), es, a, params)
        e, u = info["e"], info["u"]
        ise = ise + jnp.where(alive, dt * jnp.sum(e * e), 0.0)
        effort = effort + jnp.where(alive, dt * jnp.sum(u * u), 0.0)
        jet = jet + jnp.where(alive & (n > 0), jnp.sum(jnp.abs(u - u_prev)), 0.0)
        n1 = n + alive.astype(n.dtype)
        still = alive & ~info["terminated"]
        keep = lambda new, old: jnp.where(still, new, old)  # noqa: E731 (frozen once out: finite, no gradient)
        es1, cs1 = jax.tree.map(keep, es1, es), jax.tree.map(keep, cs1, cs)
        return (es1, cs1, keep(obs1, obs), still, jnp.where(alive, u, u_prev), ise, effort, jet, n1), None

    (_, _, _, alive, _, ise, effort, jet, n), _ = jax.lax.scan(step, carry0, jnp.arange(steps))
    out = ~alive  # left the envelope (at the last step too: the benchmark's ``terminated``)
    charged = ise + jnp.where(out, 3.0 * params.x_max**2 * (steps - n) * dt, 0.0)
    smooth = jet / (jnp.maximum(n - 1, 1) * ip.K1T.shape[1]) / dt
    return {"ise": charged, "effort": effort, "smoothness": smooth, "terminated": out}


def surrogate(metrics: dict[str, dict[str, Any]], base: dict[str, dict[str, Any]]) -> tuple[Any, dict[str, Any]]:
    """The search's :func:`~agents.benchmark.gain_search.objective` in JAX on paired twin metrics: the worst
    condition's geometric-mean ISE ratio, plus the penalties; returns it and the per-condition ratios."""
    import jax.numpy as jnp

    ratios, worst, excess = {}, -jnp.inf, 0.0
    for c in metrics:
        r = {k: jnp.exp(jnp.mean(jnp.log(jnp.maximum(metrics[c][k], 1e-12) / jnp.maximum(base[c][k], 1e-12))))
             for k in ("ise", "effort", "smoothness")}  # fmt: skip
        r["terminated"] = jnp.sum(metrics[c]["terminated"])
        worst = jnp.maximum(worst, r["ise"])
        excess = excess + jnp.maximum(0.0, r["effort"] - 1) + jnp.maximum(0.0, r["smoothness"] - 1) + r["terminated"]
        ratios[c] = r
    return worst + PENALTY * excess, ratios


def descend(
    steps: int = 100,
    lr: float = 0.1,
    n: int = N_EPISODES,
    conditions: tuple[str, ...] = CONDITIONS,
    seed: int = 0,
    suites: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Adam on z from the paper's gains, projected onto the search's box; the best iterate scored on the numba env
    as the search scores a trial. Returns the record (every iterate, the compile time apart, the wall time).
    ``suites``: other episodes by name in place of the validation conditions (tests: shorter ones)."""
    import jax
    import jax.numpy as jnp
    import optax

    from agents.benchmark.gain_search import fly

    with jax.enable_x64(True):  # float64 here only, as the numba env (the flag is JAX's, process-wide otherwise)
        start = time.perf_counter()
        loop = ClosedLoop(n, conditions, seed, suites)
        conditions = loop.conditions
        z0 = jnp.log(jnp.asarray(PAPER))
        base = jax.jit(loop.metrics)(z0)

        def loss(z: Any) -> tuple[Any, Any]:
            return surrogate(loop.metrics(z), base)

        value_and_grad = jax.jit(jax.value_and_grad(loss, has_aux=True))
        t0 = time.perf_counter()
        jax.block_until_ready(value_and_grad(z0))
        compile_s = time.perf_counter() - t0
        built_s = t0 - start
        t0 = time.perf_counter()
        rows, best, backtracks = _adam(value_and_grad, z0, steps, lr)
        descent_s = time.perf_counter() - t0
    gains = gains_of(best["z"])
    t0 = time.perf_counter()
    ratios = paired_ratios(fly(gains, n, conditions, suites), fly(None, n, conditions, suites))
    score_s = time.perf_counter() - t0
    return {
        "gains": gains,
        "validation_ratios": ratios,
        "objective": objective(ratios),
        "surrogate_objective": best["objective"],
        "best_iterate": best["iterate"],
        "descent": {
            "optimizer": f"optax {optax.__version__} adam, step {lr} decayed to {lr * DECAY:g} (cosine), projected onto gain_search.RANGES (log)",
            "jax": jax.__version__,
            "steps": steps,
            "backtracks": backtracks,
            "episodes_per_condition": n,
            "conditions": list(conditions),
            "noise_seed": seed,
            "start": dict(zip(NAMES, PAPER, strict=True)),
            "build_s": built_s,
            "compile_s": compile_s,
            "descent_s": descent_s,
            "score_s": score_s,
            "wall_s": time.perf_counter() - start,
        },
        "iterates": rows,
    }


def _adam(value_and_grad: Any, z0: Any, steps: int, lr: float) -> tuple[list[dict[str, Any]], dict[str, Any], int]:
    """The descent's loop: every evaluation's row, the best row, the backtracks (see :func:`descend`)."""
    import jax.numpy as jnp
    import optax

    opt = optax.adam(optax.cosine_decay_schedule(lr, max(steps, 1), alpha=DECAY))
    z, state = z0, opt.init(z0)
    low, high = jnp.asarray(LOW), jnp.asarray(HIGH)
    rows, best, prev, backtracks = [], None, None, 0
    t0 = time.perf_counter()
    for i in range(steps + 1):
        (value, ratios), grad = value_and_grad(z)
        value, finite = float(value), bool(np.isfinite(float(value)) and np.all(np.isfinite(np.asarray(grad))))
        rows.append({"iterate": i, "z": np.asarray(z).tolist(), "objective": value if np.isfinite(value) else None,
                     "wall_s": time.perf_counter() - t0, "backtracked": not finite,
                     "ratios": {c: {k: float(v) for k, v in r.items()} for c, r in ratios.items()} if finite else None})  # fmt: skip
        if not finite:  # the loop's sensitivity overflowed here (a stiff gain set): halfway back to the last good z
            backtracks += 1
            if prev is None or backtracks > MAX_BACKTRACKS:
                raise FloatingPointError(
                    f"gain_gradient: iterate {i}: objective {value}, gradient {np.asarray(grad).tolist()} at gains "
                    f"{gains_of(z)} ({backtracks} backtracks)"
                )
            z = 0.5 * (prev + z)
            continue
        if best is None or value < best["objective"]:
            best = rows[-1]
        if i == steps:
            break
        prev = z
        updates, state = opt.update(grad, state, z)
        z = jnp.clip(optax.apply_updates(z, updates), low, high)
    return rows, best, backtracks


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=100, help="gradient steps")
    p.add_argument("--lr", type=float, default=0.1, help="Adam's step size, in log units")
    p.add_argument("--seed", type=int, default=0, help="the twin's gyro-noise key")
    gain_search.add_episode_args(p, "write the whole record to this JSON file")
    args = p.parse_args(argv)
    if args.steps < 0 or args.episodes < 1:
        p.error(f"--steps >= 0 and --episodes >= 1: got {args.steps}, {args.episodes}")
    if not (np.isfinite(args.lr) and args.lr > 0):
        p.error(f"--lr: expected a finite number > 0, got {args.lr}")
    conditions = gain_search.parse_conditions(p, args.conditions)
    result = descend(args.steps, args.lr, args.episodes, conditions, args.seed)
    print({k: result[k] for k in ("gains", "validation_ratios", "objective", "surrogate_objective", "best_iterate")})
    print({k: round(v, 2) for k, v in result["descent"].items() if k.endswith("_s")}, file=sys.stderr)
    gain_search.write_record(args.out, result)


if __name__ == "__main__":
    main()
