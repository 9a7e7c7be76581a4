"""PPO compiled with the env's JAX twin into one program (``train.py --algo jax-ppo``), PureJaxRL's design.

One update is one XLA program: ``n_steps`` agent steps of ``n_envs`` rows of :mod:`sj_gym.functional` (each agent step
``action_repeat`` base steps, a row that ends inside a repeat stopping there, an ended row restarting at a random start
time), then ``n_epochs`` passes of clipped PPO over the rollout's minibatches. Seeds are a ``vmap`` axis: ten seeds
train in one process, one program. The task is the SB3 contender's (:mod:`agents.learning.pipeline`), read from the
same hyperparameter file: the affine action map, the fixed observation scaling, the robust error reward with the
termination penalty and scale, VecNormalize's reward normalization (``norm_reward``), the training envelope and
episode length. The learner follows SB3's PPO update step for step: GAE with the time-limit bootstrap, advantages
normalized per minibatch, the clipped surrogate, an unclipped value loss (``vf_coef``), the global gradient-norm clip,
Adam with eps 1e-5, linear schedules evaluated once per rollout, SB3's ``MlpPolicy`` (separate actor and critic MLPs,
orthogonal initialisation, a state-independent log std).

The env runs in float64 (the twin equal to the numba env), the networks in float32 (as torch's). Model selection is
the SB3 runs' own: every ``eval_freq`` agent steps (at the first update boundary past it) the policy, copied into an
SB3 ``PPO`` model of the same architecture, flies the validation episodes on the numba env through the benchmark's
forward pass (:func:`agents.learning.callbacks.fly_validation`); ``best_model.zip`` is that SB3 model, so a run
directory loads, flies and exports as any ``ppo`` run's. The learning-curve wall clock counts training only
(compile and validation apart, both in ``train_summary.json``); compiled programs persist in JAX's compilation cache
(``SJ_GYM_JAX_CACHE``, default ``~/.cache/sj-gym/jax``).
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

# the TrainingSpec settings this learner implements: every other one must keep its default (else an error naming the
# field), so a training option added to the spec is refused here until this learner implements it, never ignored
IMPLEMENTS = frozenset({
    "n_timesteps", "n_envs", "action_repeat", "train_episode_seconds", "termination_penalty", "reward_scale", "error_scale",
    "normalize", "eval_freq", "action_center", "train_start_time_max", "train_env_kwargs", "obs_scale", "action_scale",
    "learner",
})  # fmt: skip
CLIP_REWARD, RMS_EPS = 10.0, 1e-8  # VecNormalize's defaults
ADAM_EPS = 1e-5  # SB3's ActorCriticPolicy's Adam (unless policy_kwargs.optimizer_kwargs.eps)


@dataclasses.dataclass(frozen=True)
class Hyper:
    """The learner's settings, resolved from the spec (schedules as their initial value and whether they decay)."""

    n_envs: int
    n_steps: int
    batch_size: int
    n_epochs: int
    gamma: float
    gae_lambda: float
    lr: float
    lr_decays: bool
    clip: float
    clip_decays: bool
    ent_coef: float
    vf_coef: float
    max_grad_norm: float
    net_arch: tuple[int, ...]
    log_std_init: float
    relu: bool
    adam_eps: float
    total_updates: int
    total_timesteps: int
    norm_reward: bool

    @property
    def rollout(self) -> int:
        return self.n_envs * self.n_steps


def _schedule(value: Any) -> tuple[float, bool]:
    return (float(value[4:]), True) if isinstance(value, str) else (float(value), False)


def hyper_of(spec: Any, source: str) -> Hyper:
    """The spec as this learner trains it; a setting it does not implement is an error naming the field."""
    from agents.learning.hyperparams import HyperparameterError

    if spec.terms:  # registered reward terms (agents.learning.terms): the native pipeline's
        name, value = next(iter(spec.terms.items()))
        raise HyperparameterError(f"{source}: {name} does not apply to --algo jax-ppo (a reward term it does not "
                                  f"implement): expected it unset, got {value!r}")  # fmt: skip
    for f in dataclasses.fields(spec):
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        if f.name not in IMPLEMENTS and f.name != "terms" and getattr(spec, f.name) != default:
            raise HyperparameterError(
                f"{source}: {f.name} does not apply to --algo jax-ppo: expected {default!r}, got {getattr(spec, f.name)!r}"
            )
    norm = spec.normalize or {}
    if norm.get("norm_obs", True) and spec.normalize:
        raise HyperparameterError(f"{source}: normalize.norm_obs: expected false for --algo jax-ppo (fixed obs_scale), got true")
    unknown = sorted(set(norm) - {"norm_obs", "norm_reward"})
    if unknown:
        raise HyperparameterError(f"{source}: normalize: --algo jax-ppo takes norm_obs and norm_reward, got {unknown}")
    L, pk = spec.learner, dict(spec.learner.get("policy_kwargs", {}))
    for key, only in (("ortho_init", True), ("squash_output", False)):
        if pk.get(key, only) != only:
            raise HyperparameterError(f"{source}: policy_kwargs.{key}: expected {only} for --algo jax-ppo, got {pk[key]}")
    opt_kw = dict(pk.get("optimizer_kwargs", {}))
    if set(opt_kw) - {"eps"}:
        raise HyperparameterError(
            f"{source}: policy_kwargs.optimizer_kwargs: --algo jax-ppo takes eps only, got {sorted(opt_kw)}"
        )
    arch = pk.get("net_arch", [64, 64])
    if isinstance(arch, dict):
        if arch.get("pi") != arch.get("vf"):
            raise HyperparameterError(f"{source}: policy_kwargs.net_arch: expected one list for --algo jax-ppo, got {arch}")
        arch = arch["pi"]
    n_envs, n_steps, batch = spec.n_envs, int(L.get("n_steps", 2048)), int(L.get("batch_size", 64))
    if (n_envs * n_steps) % batch:
        raise HyperparameterError(
            f"{source}: batch_size: expected a divisor of n_envs * n_steps = {n_envs * n_steps} for --algo jax-ppo, got {batch}"
        )
    lr, lr_decays = _schedule(L.get("learning_rate", 3e-4))
    clip, clip_decays = _schedule(L.get("clip_range", 0.2))
    return Hyper(
        n_envs=n_envs, n_steps=n_steps, batch_size=batch, n_epochs=int(L.get("n_epochs", 10)),
        gamma=float(L.get("gamma", 0.99)), gae_lambda=float(L.get("gae_lambda", 0.95)), lr=lr, lr_decays=lr_decays,
        clip=clip, clip_decays=clip_decays, ent_coef=float(L.get("ent_coef", 0.0)), vf_coef=float(L.get("vf_coef", 0.5)),
        max_grad_norm=float(L.get("max_grad_norm", 0.5)), net_arch=tuple(int(w) for w in arch),
        log_std_init=float(pk.get("log_std_init", 0.0)), relu=pk.get("activation_fn", "tanh") == "relu", adam_eps=float(opt_kw.get("eps", ADAM_EPS)),
        total_updates=-(-spec.n_timesteps // (n_envs * n_steps)), total_timesteps=int(spec.n_timesteps), norm_reward=bool(norm.get("norm_reward", False)),
    )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Task:
    """The training task as arrays: the twin and its params (the training scenario, episodes of ``train_episode_seconds``),
    the action map's centre and scale, the observation divisors, the reward's terms, the repeat and the start steps."""

    env: Any
    params: Any
    prior: Any
    center: np.ndarray
    action_scale: float
    obs_scale: np.ndarray
    error_scale: float
    penalty: float
    reward_scale: float
    action_repeat: int
    start_k_max: int


def task_of(spec: Any, env_id: str, env_kwargs: dict[str, Any]) -> Task:
    """The task of ``spec`` on ``env_id``: the twin's params from sj_gym's scenario (``train_env_kwargs`` applied),
    the action centre from the training prior (never the truth), as :class:`~agents.learning.vec_env.NativeVecEnv`."""
    import sj_gym
    from agents.learning.pipeline import action_center
    from sj_gym import functional

    sc = sj_gym.with_overrides(sj_gym.ENV_IDS[env_id], **{**env_kwargs, **spec.train_env_kwargs})
    steps = max(1, round(spec.train_episode_seconds / sc.dt))
    params = functional.params_of(sc).replace(max_steps_in_episode=steps)
    scale = np.ones(16) if spec.obs_scale is None else np.asarray(spec.obs_scale, np.float64)
    return Task(
        env=functional.SyntheticJetFunctional(env_id, params), params=params, prior=sc.prior, center=action_center(spec, sc.prior),
        action_scale=float(spec.action_scale), obs_scale=scale, error_scale=float(spec.error_scale),
        penalty=float(spec.termination_penalty), reward_scale=float(spec.reward_scale),
        action_repeat=int(spec.action_repeat), start_k_max=round(spec.train_start_time_max / sc.dt),
    )  # fmt: skip


# ---- the networks: SB3's MlpPolicy (weights (in, out); torch's Linear holds the transpose)


def init_network(key: Any, hp: Hyper, obs_dim: int, act_dim: int) -> dict[str, Any]:
    """SB3's orthogonal initialisation: hidden layers gain sqrt(2), the action head 0.01, the value head 1, biases 0."""
    import jax
    import jax.numpy as jnp

    def mlp(key: Any, widths: tuple[int, ...], head: int, head_gain: float) -> list[tuple[Any, Any]]:
        layers, n_in = [], obs_dim
        keys = jax.random.split(key, len(widths) + 1)
        for k, w in zip(keys, (*widths, head), strict=True):
            gain = head_gain if w == head and len(layers) == len(widths) else float(np.sqrt(2))
            W = jax.nn.initializers.orthogonal(gain)(k, (n_in, w), jnp.float32)
            layers.append((W, jnp.zeros(w, jnp.float32)))
            n_in = w
        return layers

    k_pi, k_vf = jax.random.split(key)
    return {
        "pi": mlp(k_pi, hp.net_arch, act_dim, 0.01),
        "vf": mlp(k_vf, hp.net_arch, 1, 1.0),
        "log_std": jnp.full(act_dim, hp.log_std_init, jnp.float32),
    }


def _mlp(layers: list[tuple[Any, Any]], x: Any, relu: bool) -> Any:
    import jax

    act = jax.nn.relu if relu else jax.numpy.tanh
    for W, b in layers[:-1]:
        x = act(x @ W + b)
    W, b = layers[-1]
    return x @ W + b


def _log_prob(mean: Any, log_std: Any, a: Any) -> Any:
    import jax.numpy as jnp

    z = (a - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z * z - log_std - 0.5 * jnp.log(2 * jnp.pi), axis=-1)


# ---- the training loop


class Runner(NamedTuple):
    """Everything one update reads and writes, per seed (a pytree: the seeds are its leading axis)."""

    net: Any
    opt: Any
    env: Any  # the twin's EnvState per row
    obs: Any  # the policy's observation per row (float32, scaled)
    ret: Any  # VecNormalize's discounted return per row
    rms: Any  # (mean, var, count) of those returns
    key: Any
    update: Any  # updates done


def _policy_obs(obs: Any, task: Task) -> Any:
    import jax.numpy as jnp

    from agents.learning.pipeline import OBS_CLIP

    return jnp.clip(obs.astype(jnp.float64) / task.obs_scale, -OBS_CLIP, OBS_CLIP).astype(jnp.float32)


def _agent_step(task: Task, key: Any, state: Any, r: Any) -> tuple[Any, ...]:
    """One row's decision: ``action_repeat`` base steps under the affine action (stopping where the episode ends),
    the training reward summed; returns (state, policy obs, reward, terminated, truncated)."""
    import jax
    import jax.numpy as jnp

    env, p = task.env, task.params
    a = jnp.clip(task.center + task.action_scale * jnp.clip(r, -1.0, 1.0).astype(jnp.float64), -1.0, 1.0).astype(jnp.float32)

    def base(carry: tuple[Any, ...], k: Any) -> tuple[tuple[Any, ...], None]:
        state, obs, total, term, trunc = carry
        active = ~(term | trunc)
        o, nxt, _, _, info = env.step_env(k, state, a, p)
        e = info["e"]
        err = jnp.sum(e * e)
        cost = task.error_scale**2 * jnp.log1p(err / task.error_scale**2) if task.error_scale else err
        reward = (-p.dt * cost - task.penalty * info["terminated"]) * task.reward_scale
        state = jax.tree.map(lambda new, old: jnp.where(active, new, old), nxt, state)
        return (state, jnp.where(active, o, obs), total + jnp.where(active, reward, 0.0),
                term | (active & info["terminated"]), trunc | (active & info["truncated"])), None  # fmt: skip

    init = (state, jnp.zeros(16, jnp.float32), jnp.zeros(()), jnp.zeros((), bool), jnp.zeros((), bool))
    (state, obs, total, term, trunc), _ = jax.lax.scan(base, init, jax.random.split(key, task.action_repeat), unroll=True)
    return state, _policy_obs(obs, task), total, term, trunc


def _restart(task: Task, key: Any) -> tuple[Any, Any]:
    """A fresh training episode at a random start step in [0, start_k_max]: (policy obs, state)."""
    import jax

    k_start, k_reset = jax.random.split(key)
    k0 = jax.random.randint(k_start, (), 0, task.start_k_max + 1)
    obs, state = task.env.reset_at(k_reset, task.params, k0)
    return _policy_obs(obs, task), state


def start(task: Task, hp: Hyper, seed: int) -> Runner:
    """The runner of one seed: the networks initialised, the optimizer, ``n_envs`` fresh episodes."""
    import jax
    import jax.numpy as jnp

    key = jax.random.key(seed)
    key, k_net, k_env = jax.random.split(key, 3)
    net = init_network(k_net, hp, 16, 6)
    obs, env = jax.vmap(lambda k: _restart(task, k))(jax.random.split(k_env, hp.n_envs))
    rms = (jnp.zeros(()), jnp.ones(()), jnp.asarray(1e-4))
    return Runner(net, _optimizer(hp).init(net), env, obs, jnp.zeros(hp.n_envs), rms, key, jnp.zeros((), jnp.int32))


def progress_remaining(hp: Hyper, update: Any) -> Any:
    """SB3's ``progress_remaining`` at update ``update``'s (0-based) gradient steps, its rollout counted: a linear
    schedule's factor (clamped at 0 as SB3's ``LinearSchedule``, once the last rollout passes ``n_timesteps``)."""
    import jax.numpy as jnp

    return jnp.maximum(0.0, 1.0 - (update + 1) * hp.rollout / hp.total_timesteps)


def _optimizer(hp: Hyper) -> Any:
    """The gradient-norm clip, then Adam at the rollout's learning rate (one value per update, as SB3 sets it)."""
    import optax

    per_update = hp.n_epochs * (hp.rollout // hp.batch_size)

    def lr(count: Any) -> Any:
        return hp.lr * progress_remaining(hp, count // per_update) if hp.lr_decays else hp.lr

    return optax.chain(optax.clip_by_global_norm(hp.max_grad_norm), optax.adam(lr, eps=hp.adam_eps))


def _rms_update(rms: tuple[Any, Any, Any], x: Any) -> tuple[Any, Any, Any]:
    """SB3's RunningMeanStd.update with one batch (parallel variance)."""
    import jax.numpy as jnp

    mean, var, count = rms
    b_mean, b_var, n = jnp.mean(x), jnp.var(x), x.shape[0]
    delta, tot = b_mean - mean, count + n
    m2 = var * count + b_var * n + delta**2 * count * n / tot
    return mean + delta * n / tot, m2 / tot, tot


def gae(hp: Hyper, reward: Any, value: Any, done: Any, last_value: Any) -> Any:
    """Generalized advantage estimates over a rollout (time first), SB3's ``compute_returns_and_advantage``: ``done``
    cuts the bootstrap where an episode ended (a truncation's value is already in its reward)."""
    import jax
    import jax.numpy as jnp

    def back(carry: tuple[Any, Any], x: tuple[Any, ...]) -> tuple[tuple[Any, Any], Any]:
        adv, next_value = carry
        r, v, d = x
        live = 1.0 - d.astype(jnp.float32)
        delta = r + hp.gamma * next_value * live - v
        adv = delta + hp.gamma * hp.gae_lambda * live * adv
        return (adv, v), adv

    _, adv = jax.lax.scan(back, (jnp.zeros_like(last_value), last_value), (reward, value, done), reverse=True, unroll=16)
    return adv


def policy(net: dict[str, Any], obs: Any, relu: bool = False) -> tuple[Any, Any]:
    """The actor's mean action and the critic's value for a batch of policy observations."""
    return _mlp(net["pi"], obs, relu), _mlp(net["vf"], obs, relu)[..., 0]


def ppo_loss(hp: Hyper, net: dict[str, Any], batch: tuple[Any, ...], clip: Any) -> Any:
    """SB3's PPO loss of one minibatch (obs, actions, old log-probabilities, advantages, returns): the clipped
    surrogate of the minibatch-normalized advantages, ``vf_coef`` times the value MSE, minus ``ent_coef`` entropy."""
    import jax.numpy as jnp

    obs, a, logp_old, adv, returns = batch
    mean, value = policy(net, obs, hp.relu)
    ratio = jnp.exp(_log_prob(mean, net["log_std"], a) - logp_old)
    adv = (adv - adv.mean()) / (adv.std(ddof=1) + 1e-8)  # SB3: torch's std (unbiased)
    surrogate = jnp.minimum(adv * ratio, adv * jnp.clip(ratio, 1 - clip, 1 + clip))
    entropy = jnp.sum(0.5 + 0.5 * jnp.log(2 * jnp.pi) + net["log_std"])
    return -surrogate.mean() + hp.vf_coef * jnp.mean((returns - value) ** 2) - hp.ent_coef * entropy


def learn(hp: Hyper, net: Any, opt_state: Any, traj: tuple[Any, ...], last_value: Any, update: Any, key: Any) -> tuple[Any, ...]:
    """SB3's ``PPO.train`` on one rollout (time first: obs, actions, log-probabilities, values, rewards, dones):
    GAE, then ``n_epochs`` passes over a fresh permutation in minibatches of ``batch_size``, each one gradient step.
    Returns (net, optimizer state, each minibatch's loss: (n_epochs, minibatches))."""
    import jax
    import optax

    t_obs, t_a, t_logp, t_value, t_reward, t_done = traj
    advantages = gae(hp, t_reward, t_value, t_done, last_value)
    flat = jax.tree.map(lambda x: x.reshape(hp.rollout, *x.shape[2:]), (t_obs, t_a, t_logp, advantages, advantages + t_value))
    clip = hp.clip * progress_remaining(hp, update) if hp.clip_decays else hp.clip
    opt = _optimizer(hp)

    def minibatch(c: tuple[Any, Any], b: tuple[Any, ...]) -> tuple[tuple[Any, Any], Any]:
        net, opt_state = c
        value, grads = jax.value_and_grad(lambda n: ppo_loss(hp, n, b, clip))(net)
        updates, opt_state = opt.update(grads, opt_state, net)
        return (optax.apply_updates(net, updates), opt_state), value

    def epoch(carry: tuple[Any, ...], k: Any) -> tuple[tuple[Any, ...], Any]:
        perm = jax.random.permutation(k, hp.rollout)
        return jax.lax.scan(minibatch, carry, jax.tree.map(lambda x: x[perm].reshape(-1, hp.batch_size, *x.shape[1:]), flat))

    (net, opt_state), losses = jax.lax.scan(epoch, (net, opt_state), jax.random.split(key, hp.n_epochs))
    return net, opt_state, losses


def make_collect(task: Task, hp: Hyper) -> Any:
    """One agent step of ``n_envs`` rows for ``lax.scan``: sample the Gaussian policy, step the task, normalize the
    reward as VecNormalize, bootstrap truncations as SB3's PPO, restart ended rows; emits the rollout's entries."""
    import jax
    import jax.numpy as jnp

    step = jax.vmap(lambda k, s, r: _agent_step(task, k, s, r))
    restart = jax.vmap(lambda k: _restart(task, k))

    def collect(carry: tuple[Any, ...], _: None) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        net, env, obs, ret, rms, key = carry
        key, k_act, k_step, k_new = jax.random.split(key, 4)
        mean, value = policy(net, obs, hp.relu)
        a = mean + jnp.exp(net["log_std"]) * jax.random.normal(k_act, mean.shape, jnp.float32)
        logp = _log_prob(mean, net["log_std"], a)
        env, nobs, reward, term, trunc = step(jax.random.split(k_step, hp.n_envs), env, a)
        if hp.norm_reward:  # VecNormalize: the running std of the discounted return, updated before it divides
            ret = ret * hp.gamma + reward
            rms = _rms_update(rms, ret)
            reward = jnp.clip(reward / jnp.sqrt(rms[1] + RMS_EPS), -CLIP_REWARD, CLIP_REWARD)
        done = term | trunc
        ret = jnp.where(done, 0.0, ret)
        # SB3's time-limit bootstrap: a truncated (not terminated) row's reward + gamma V(terminal observation)
        reward = reward.astype(jnp.float32) + jnp.where(trunc & ~term, hp.gamma * _mlp(net["vf"], nobs, hp.relu)[..., 0], 0.0)
        fresh_obs, fresh = restart(jax.random.split(k_new, hp.n_envs))
        env = jax.tree.map(lambda f, s: jnp.where(done.reshape(-1, *[1] * (s.ndim - 1)), f, s), fresh, env)
        nobs = jnp.where(done[:, None], fresh_obs, nobs)
        return (net, env, nobs, ret, rms, key), (obs, a, logp, value, reward, done)

    return collect


def make_update(task: Task, hp: Hyper) -> Any:
    """``update(runner) -> (runner, stats)``: one rollout and one PPO update of one seed (pure; vmap it over seeds)."""
    import jax

    collect = make_collect(task, hp)

    def update(runner: Runner) -> tuple[Runner, dict[str, Any]]:
        (net, env, obs, ret, rms, key), traj = jax.lax.scan(
            collect, (runner.net, runner.env, runner.obs, runner.ret, runner.rms, runner.key), None, hp.n_steps
        )
        key, k_learn = jax.random.split(key)
        net, opt_state, loss = learn(hp, net, runner.opt, traj, policy(net, obs, hp.relu)[1], runner.update, k_learn)
        stats = {"loss": loss.mean(), "reward": traj[4].mean(), "episodes_ended": traj[5].sum()}
        return Runner(net, opt_state, env, obs, ret, rms, key, runner.update + 1), stats

    return update


# ---- SB3's layout: the trained networks as an SB3 PPO model (loads, flies and exports as a ``ppo`` run's)


def to_state_dict(net: dict[str, Any]) -> dict[str, Any]:
    """The networks as SB3 ``MlpPolicy``'s state dict (torch tensors; weights transposed to torch's (out, in))."""
    import torch

    def t(x: Any) -> Any:
        return torch.as_tensor(np.array(x, dtype=np.float32))

    sd = {"log_std": t(net["log_std"])}
    for part, head in (("pi", "action_net"), ("vf", "value_net")):
        *hidden, (W, b) = net[part]
        for i, (Wh, bh) in enumerate(hidden):
            name = "policy_net" if part == "pi" else "value_net"
            sd[f"mlp_extractor.{name}.{2 * i}.weight"], sd[f"mlp_extractor.{name}.{2 * i}.bias"] = t(np.asarray(Wh).T), t(bh)
        sd[f"{head}.weight"], sd[f"{head}.bias"] = t(np.asarray(W).T), t(b)
    return sd


def sb3_shell(spec: Any, env_id: str, env_kwargs: dict[str, Any], seed: int) -> Any:
    """An SB3 PPO model with the run's hyperparameters, architecture and spaces (its training envs, never stepped),
    into which the JAX weights go: the zip an SB3 ``ppo`` run of the same file would save."""
    from stable_baselines3 import PPO

    from agents.learning.envs import build_vec_env

    venv = build_vec_env(env_id, env_kwargs, spec, spec.n_envs, seed, full_episode=False, vec_env="native")
    return PPO(spec.learner.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", **spec.learner_kwargs("ppo"))


def load_into(model: Any, net: dict[str, Any], timesteps: int) -> Any:
    model.policy.load_state_dict(to_state_dict(net))
    model.num_timesteps = int(timesteps)
    return model


# ---- a run: the seeds vmapped, validated between updates, written in train.py's run-directory layout


def compilation_cache() -> str:
    """JAX's persistent compilation cache (``SJ_GYM_JAX_CACHE``, default ``~/.cache/sj-gym/jax``): a second run of the
    same program loads it instead of compiling."""
    import jax

    path = os.environ.get("SJ_GYM_JAX_CACHE") or str(Path.home() / ".cache" / "sj-gym" / "jax")
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return path


def train_runs(spec: Any, env_id: str, env_kwargs: dict[str, Any], runs: dict[int, Path], log: bool = True,
               on_eval: Any = None) -> dict[int, dict[str, Any]]:  # fmt: skip
    """Train one run per seed (``runs``: seed -> run directory), the seeds one ``vmap`` axis of one program; write
    each run's ``model.zip``, ``best_model.zip`` (the lowest validation ISE), ``learning_curve.csv`` (its wall: the
    training seconds, compile and validations apart) and ``train_summary.json``. Returns the summaries."""
    import jax
    import jax.numpy as jnp

    from agents.files import atomic_write_json
    from agents.learning.callbacks import LearningCurve, fly_validation, validation_flights
    from agents.learning.checkpoints import save_model
    from sj_gym.suites import N_VALIDATION, validation_suite

    cache = compilation_cache()
    hp, seeds = hyper_of(spec, "--algo jax-ppo"), list(runs)
    flights, _ = validation_flights(validation_suite(N_VALIDATION, overrides=env_kwargs), env_kwargs, 0.0)
    shells = {s: sb3_shell(spec, env_id, env_kwargs, s) for s in seeds}
    curves = {s: LearningCurve(runs[s] / "learning_curve.csv", log=log, on_eval=on_eval) for s in seeds}
    best = dict.fromkeys(seeds, float("inf"))
    with jax.enable_x64(True):
        task = task_of(spec, env_id, env_kwargs)
        runner = jax.vmap(lambda s: start(task, hp, s))(jnp.asarray(seeds))
        t0 = time.perf_counter()
        update = jax.jit(jax.vmap(make_update(task, hp))).lower(runner).compile()
        compile_s, train_s, validation_s, next_eval = time.perf_counter() - t0, 0.0, 0.0, spec.eval_freq
        for u in range(hp.total_updates):
            t0 = time.perf_counter()
            runner, _ = update(runner)
            jax.block_until_ready(runner.net)
            train_s += time.perf_counter() - t0
            steps = (u + 1) * hp.rollout
            if steps < next_eval and u < hp.total_updates - 1:
                continue
            t0 = time.perf_counter()
            next_eval = (steps // spec.eval_freq + 1) * spec.eval_freq
            nets = jax.device_get(runner.net)
            for i, s in enumerate(seeds):
                model = load_into(shells[s], jax.tree.map(lambda x, i=i: x[i], nets), steps)
                ise = fly_validation(model, spec, task.prior, None, flights, {})[0]
                if ise < best[s]:
                    best[s] = ise
                    save_model(model, runs[s] / "best_model.zip")
                curves[s].record(steps, ise, wall=train_s)
            validation_s += time.perf_counter() - t0
    summaries = {}
    for i, s in enumerate(seeds):
        save_model(load_into(shells[s], jax.tree.map(lambda x, i=i: x[i], nets), steps), runs[s] / "model.zip")
        summaries[s] = {
            "num_timesteps": steps, "train_wall_s": train_s, "agent_steps_per_s": steps / train_s,
            "seeds_vmapped": len(seeds), "agent_steps_per_s_all_seeds": len(seeds) * steps / train_s,
            "compile_s": compile_s, "validation_s": validation_s, "device": str(jax.devices()[0]),
            "compilation_cache": cache,
        }  # fmt: skip
        atomic_write_json(runs[s] / "train_summary.json", summaries[s])
    return summaries
