"""Training at an actuator budget: the tracking reward under two constraints, the policy's effort and jet rate each at
most ``budget`` times the adaptive inverse's on the same training episodes, enforced by one Lagrange multiplier per
constraint updated by projected dual ascent (the PPO-Lagrangian of OmniSafe and safety-gymnasium's baselines, in its
reward-shaping form, RCPO: Tessler et al., 2019).

Paired, as the benchmark pairs: beside each training row a **shadow** row of the same env flies the paper's adaptive
inverse on the same episode (the same seed, so the same jets, faults, disturbances and gyro noise, and the same start
time), reset when the policy's row is. Per base step ``k`` and row, with the jets' deflections ``u`` (deg, the
benchmark's ``control_effort`` and ``smoothness_u`` integrands):

- effort ``c_e = dt ||u_k||^2``, jet rate ``c_r = ||u_k - u_(k-1)||_1`` (0 on an episode's first step);
- the constraint's cost of the step, in the training reward's units: ``|r_inverse| (c_policy - c_inverse) /
  mean(c_inverse)``, with ``|r_inverse|`` the mean magnitude of the inverse's own training reward per step and the
  means over all paired steps so far; so at ``lambda = 1``, spending twice the inverse's effort costs what the
  inverse's whole tracking error does, whatever the reward's form or the scenario;
- the shaped reward ``(r - lambda_e cost_e - lambda_r cost_r) / (1 + lambda_e + lambda_r)`` (OmniSafe's normalization,
  so the reward's scale does not grow with the multipliers).

The dual step ``lambda <- max(0, lambda + lagrange_lr (J - budget))`` reads one of two measures of ``J``
(``lagrange_measure``):

- ``rollout`` (OmniSafe's): after each rollout, per constraint and per part of a mixed batch (each part one training
  condition: plain, noise-free ``train_noise_free_envs``, lagged ``train_lagged_envs``), the ratio of the rollout's
  sums ``J = sum c_policy / sum c_inverse`` (paired steps only). It measures the *stochastic* policy: its exploration
  noise moves the jets at every decision, which the deployed, deterministic policy does not (measured: on clean
  training episodes the ratio of jet rates stayed 11-20 while the deterministic policy's was 1.2-1.8 on validation,
  and the multiplier kept rising);
- ``validation`` (the default): after each validation (every ``eval_freq``), ``J`` is the worst validation condition's
  paired IQM ratio of the deterministic policy, exactly what model selection reads; one pair of multipliers for every
  part. A shadow row that leaves the training envelope
before its policy row ends pairs nothing until both restart (its steps count in neither sum).

What this is not: OmniSafe's PPOLag also learns a separate cost critic; here one critic learns the shaped reward (the
multipliers change slowly, per rollout). Model selection (:class:`agents.learning.callbacks.ValidationCallback`) keeps
the lowest validation ISE among the evaluations whose paired IQM effort and jet-rate ratios on the validation
episodes are both at most ``budget``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.controllers.residual import BatchedBase

CONSTRAINTS = ("effort", "jet_rate")  # the two constrained quantities, in the multipliers' order


def step_costs(u: np.ndarray, u_prev: np.ndarray, first: np.ndarray, dt: float) -> np.ndarray:
    """``(n, 2)``: each row's effort ``dt ||u||^2`` and jet rate ``||u - u_prev||_1`` (0 where ``first``) of one base
    step."""
    u = np.asarray(u, dtype=np.float64)
    rate = np.where(first, 0.0, np.abs(u - u_prev).sum(axis=-1))
    return np.stack([dt * (u**2).sum(axis=-1), rate], axis=-1)


def dual_ascent(lambdas: np.ndarray, ratios: np.ndarray, budget: float, lr: float) -> np.ndarray:
    """One projected dual-ascent step: ``max(0, lambda + lr (J - budget))`` per constraint."""
    return np.maximum(0.0, np.asarray(lambdas, dtype=np.float64) + lr * (np.asarray(ratios, dtype=np.float64) - budget))


class PairedBudget:
    """The shadow rows of one native training batch and the constraint costs of its steps.

    ``venv`` is the policy's :class:`~sj_gym.vector.SyntheticJetVectorEnv`; the shadow is a second one of the same
    scenario and episode length, flown by the adaptive inverse from the prior alone. The driver calls :meth:`reset`
    and :meth:`reset_rows` exactly as it resets ``venv`` (same seeds and options) and :meth:`shape` after every base
    step of ``venv`` with the step's reward and ``info["u"]``."""

    def __init__(self, venv: Any, spec: Any, lambdas: np.ndarray | None = None) -> None:
        from agents.learning.pipeline import TrainingReward

        n = venv.num_envs
        self.dt, self.budget = venv.scenario.dt, float(spec.budget)
        self.inverse_reward = TrainingReward(spec, self.dt, n)  # the inverse's training reward: the costs' units
        self.shadow = venv.twin()
        self.inverse = BatchedBase(venv.scenario.prior, n)
        self.lambdas = np.zeros(len(CONSTRAINTS)) if lambdas is None else np.asarray(lambdas, dtype=np.float64)
        self._u_prev = np.zeros((2, n, 6))  # (policy, inverse) previous deflections
        self._first = np.ones(n, dtype=bool)
        self._paired = np.ones(n, dtype=bool)  # the shadow row is still flying beside its policy row
        self._obs = np.zeros((n, 16), np.float32)
        self.rollout = np.zeros((2, len(CONSTRAINTS)))  # (policy, inverse) sums since the last dual step
        self.total = np.zeros(len(CONSTRAINTS) + 1)  # the inverse's sums (costs, |reward|) over every paired step...
        self.total_steps = 0  # ...and their count: the costs' scale

    def reset(self, seeds: list[int] | None, options: dict[str, Any] | None) -> None:
        obs, _ = self.shadow.reset(seed=seeds, options=options)
        self._restart(np.ones(self.shadow.num_envs, dtype=bool), obs)

    def reset_rows(self, mask: np.ndarray, options: dict[str, Any] | None) -> None:
        self._restart(mask, self.shadow.reset_rows(mask, options))

    def _restart(self, mask: np.ndarray, obs: np.ndarray) -> None:
        self._obs = self._obs.copy()
        self._obs[mask] = obs if len(obs) == mask.sum() else obs[mask]
        self.inverse.reset_rows(mask)
        self.inverse_reward.restart(mask)
        self._first[mask] = True
        self._paired[mask] = True

    def shape(self, reward: np.ndarray, u_policy: np.ndarray, active: np.ndarray | None) -> np.ndarray:
        """Step the shadow rows of ``active`` (None: all) and return the shaped reward of the step."""
        n = self.shadow.num_envs
        stepped = np.ones(n, dtype=bool) if active is None else active.copy()
        paired = stepped & self._paired
        act = self.inverse.act(self._obs, paired)
        obs, rew, term, _, info = self.shadow.advance(act, paired if not paired.all() else None)
        self._obs = obs.astype(np.float32)
        inverse_reward = np.abs(self.inverse_reward(rew, info, term, paired))
        costs = np.stack([step_costs(u_policy, self._u_prev[0], self._first, self.dt),
                          step_costs(info["u"], self._u_prev[1], self._first, self.dt)])  # fmt: skip
        costs[:, ~paired] = 0.0
        self._u_prev[0][stepped] = np.asarray(u_policy)[stepped]
        self._u_prev[1][paired] = np.asarray(info["u"])[paired]
        self._first[stepped] = False
        self._paired &= ~(term & paired)  # the inverse left the envelope: nothing more to pair until the restart
        self.rollout += costs.sum(axis=1)
        self.total += np.append(costs[1].sum(axis=0), inverse_reward[paired].sum())
        self.total_steps += int(paired.sum())
        mean = self.total / max(self.total_steps, 1)
        cost = mean[-1] * ((costs[0] - costs[1]) / np.maximum(mean[:-1], 1e-12)) @ self.lambdas
        shaped = (reward - np.where(paired, cost, 0.0)) / (1.0 + self.lambdas.sum())
        return np.where(stepped, shaped, 0.0)

    def take_rollout(self) -> np.ndarray:
        """``(2, 2)``: the (policy, inverse) sums of (effort, jet rate) since the last call, and clear them."""
        out, self.rollout = self.rollout, np.zeros_like(self.rollout)
        return out


def budgets_of(venv: Any) -> list[PairedBudget]:
    """The :class:`PairedBudget` of each native part of a training VecEnv (through VecNormalize and a stacked batch)."""
    while hasattr(venv, "venv") and not hasattr(venv, "budget"):
        venv = venv.venv
    parts = getattr(venv, "parts", [venv])
    return [p.budget for p in parts if getattr(p, "budget", None) is not None]


def rollout_ratios(sums: np.ndarray) -> np.ndarray:
    """Per constraint, the policy's sum over the inverse's (paired steps; 1 when the inverse spent nothing)."""
    policy, inverse = sums
    return np.where(inverse > 0, policy / np.maximum(inverse, 1e-300), 1.0)


MEASURES = ("validation", "rollout")  # what the multipliers' dual step reads (lagrange_measure)


def dual_ascent_callback(budget: float, lr: float, measure: str = "rollout") -> Any:
    """The SB3 callback of the multipliers (:class:`DualAscent`): a dual step per rollout on its paired ratios
    (``measure = "rollout"``, OmniSafe's), or per validation on the deployed policy's (``"validation"``, through
    :meth:`DualAscent.validation_step`, which :class:`~agents.learning.callbacks.ValidationCallback` calls)."""
    from stable_baselines3.common.callbacks import BaseCallback

    if measure not in MEASURES:
        raise ValueError(f"lagrange_measure: expected one of {list(MEASURES)}, got {measure!r}")

    class DualAscent(BaseCallback):
        """The multipliers of every part of the batch (one training condition each: the plain rows, the noise-free
        ones, the lagged ones). ``rollout``: after each rollout, per part, the rollout's paired ratios and one dual
        step of that part's multipliers. ``validation``: after each validation, one dual step of multipliers shared by
        every part, on the worst validation condition's paired IQM ratios of the deterministic policy. They go to the
        model too (``model.budget_lambdas``, one list per part, saved in each checkpoint, so a resumed run goes on
        from them), and ``budget/*`` to SB3's log (progress.csv: the worst part's rollout ratio, each part's
        multipliers)."""

        def _init_callback(self) -> None:
            self.parts = budgets_of(self.model.get_env())
            if not self.parts:
                raise RuntimeError("budget: the training VecEnv has no paired shadow rows (expected --vec-env native)")
            saved = getattr(self.model, "budget_lambdas", None)
            if saved is not None:
                for p, lam in zip(self.parts, saved, strict=True):
                    p.lambdas = np.asarray(lam, dtype=np.float64)

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            worst = np.zeros(len(CONSTRAINTS))
            for i, p in enumerate(self.parts):
                ratios = rollout_ratios(p.take_rollout())
                if measure == "rollout":
                    p.lambdas = dual_ascent(p.lambdas, ratios, budget, lr)
                worst = np.maximum(worst, ratios)
                for name, lam in zip(CONSTRAINTS, p.lambdas, strict=True):
                    self.logger.record(f"budget/lambda_{name}_{i}", float(lam))
            self._keep()
            for name, ratio in zip(CONSTRAINTS, worst, strict=True):
                self.logger.record(f"budget/{name}_ratio", float(ratio))

        def validation_step(self, ratios: tuple[float, ...]) -> None:
            if measure != "validation":
                return
            lambdas = dual_ascent(self.parts[0].lambdas, np.asarray(ratios), budget, lr)
            for p in self.parts:
                p.lambdas = lambdas.copy()
            self._keep()

        def _keep(self) -> None:
            self.model.budget_lambdas = [p.lambdas.tolist() for p in self.parts]

    return DualAscent()
