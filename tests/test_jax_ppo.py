"""``--algo jax-ppo`` (agents/learning/jax_ppo.py): its training task is the SB3 contender's pipeline on the numba env,
its update is SB3's PPO update, its networks are SB3's MlpPolicy, VecNormalize's reward statistics; a tiny run through
train.py writes a run directory that loads and flies as a ``ppo`` run's; options it does not implement are errors."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("optax")
torch = pytest.importorskip("torch")
jnp = jax.numpy

from agents.learning import jax_ppo  # noqa: E402
from agents.learning.hyperparams import HyperparameterError, load_hyperparams  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "sj_gym/SyntheticJet-v0"


@pytest.fixture(scope="module")
def spec():
    return load_hyperparams(ROOT / "configs" / "ppo.yml", ENV_ID)


pytestmark = pytest.mark.usefixtures("float64")  # the twin in float64 (tests/conftest.py)


def test_the_training_task_is_the_sb3_pipeline_on_the_numba_env(spec) -> None:  # noqa: ANN001
    """Two rows, one held at the trim (truncated after 2 s) and one rolling at full command (it leaves the 3 deg/s
    envelope inside a repeat), through :class:`NativeVecEnv` and the twin's agent step: the policy observations, the
    training rewards summed over the repeat (robust error, termination penalty), the flags, and the restarts."""
    from agents.learning.envs import make_native_vec_env

    spec = dataclasses.replace(spec, train_start_time_max=0.0, train_episode_seconds=2.0)
    native = make_native_vec_env(ENV_ID, {}, spec, 2)
    native.seed(0)
    obs = native.reset()
    task = jax_ppo.task_of(spec, ENV_ID, {})
    fobs, state = jax.vmap(lambda k: jax_ppo._restart(task, k))(jax.random.split(jax.random.key(0), 2))
    np.testing.assert_array_equal(np.asarray(fobs), obs)
    actions = np.array([[0.0] * 6, [1, 1, 1, -1, -1, -1]], np.float32)  # the second leaves at base step 184
    step = jax.jit(jax.vmap(lambda k, s, a: jax_ppo._agent_step(task, k, s, a)))
    ended = np.zeros((2, 2), int)  # per row: terminations, truncations
    for i in range(90):
        obs, reward, done, infos = native.step(actions)
        state, fobs, freward, term, trunc = step(jax.random.split(jax.random.key(i), 2), state, jnp.asarray(actions))
        fdone = np.asarray(term | trunc)
        np.testing.assert_array_equal(fdone, done, err_msg=f"step {i}")
        final = np.stack([infos[j]["terminal_observation"] if done[j] else obs[j] for j in range(2)])
        np.testing.assert_allclose(np.asarray(fobs), final, rtol=1e-6, atol=1e-6, err_msg=f"obs, step {i}")
        np.testing.assert_allclose(np.asarray(freward, np.float32), reward, rtol=1e-6, err_msg=f"reward, step {i}")
        for j in np.flatnonzero(done):
            assert bool(trunc[j]) == infos[j]["TimeLimit.truncated"]
            ended[j, int(bool(trunc[j]))] += 1
            o, s = jax_ppo._restart(task, jax.random.key(100 + i))
            state = jax.tree.map(lambda a, b, j=j: a.at[j].set(b), state, s)
            np.testing.assert_array_equal(np.asarray(o), obs[j])
    assert ended[0, 1] >= 2 and ended[1, 0] >= 1, ended  # truncations of the trimmed row, a termination of the other


def _small(spec, T: int, N: int, **learner):  # noqa: ANN001, ANN202
    """The committed file's spec on N envs x T steps, one full-batch minibatch per epoch (``learner``: more keys)."""
    from agents.learning.hyperparams import override_hyperparams

    return override_hyperparams(spec, {"n_envs": N, "n_steps": T, "batch_size": T * N, **learner}, "test")


def _sb3_model(spec):  # noqa: ANN001, ANN202
    from stable_baselines3 import PPO

    from agents.learning.envs import make_native_vec_env

    venv = make_native_vec_env(ENV_ID, {}, spec, spec.n_envs)
    return PPO("MlpPolicy", venv, seed=0, device="cpu", **spec.learner_kwargs("ppo"))


def _sb3_net(model) -> dict:  # noqa: ANN001
    """The SB3 policy's weights in jax_ppo's layout (the inverse of jax_ppo.to_state_dict)."""
    sd = {k: v.detach().numpy() for k, v in model.policy.state_dict().items()}

    def mlp(part: str, head: str) -> list:
        f = jnp.asarray
        hidden = [(f(sd[f"mlp_extractor.{part}.{i}.weight"].T), f(sd[f"mlp_extractor.{part}.{i}.bias"])) for i in (0, 2)]
        return [*hidden, (f(sd[f"{head}.weight"].T), f(sd[f"{head}.bias"]))]

    return {"pi": mlp("policy_net", "action_net"), "vf": mlp("value_net", "value_net"), "log_std": jnp.asarray(sd["log_std"])}


def _rollout(model, T: int, N: int, seed: int = 0) -> tuple:  # noqa: ANN001
    """A made-up rollout filled into SB3's buffer: random observations, actions from the policy, random rewards and
    episode ends (a few mid-rollout), values and log-probabilities from SB3's own networks."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(T, N, 16)).astype(np.float32)
    rewards = rng.normal(size=(T, N)).astype(np.float32)
    dones = rng.random((T, N)) < 0.15
    buf = model.rollout_buffer
    buf.reset()
    acts, logps, values = [], [], []
    for t in range(T):
        with torch.no_grad():
            o = torch.as_tensor(obs[t])
            dist = model.policy.get_distribution(o)
            a = dist.sample()
            logp, v = dist.log_prob(a), model.policy.predict_values(o).flatten()
        start = np.zeros(N, bool) if t == 0 else dones[t - 1]
        buf.add(obs[t], a.numpy(), rewards[t], start, v, logp)
        acts.append(a.numpy()), logps.append(logp.numpy()), values.append(v.numpy())
    last_obs = rng.normal(size=(N, 16)).astype(np.float32)
    with torch.no_grad():
        last_value = model.policy.predict_values(torch.as_tensor(last_obs)).flatten()
    buf.compute_returns_and_advantage(last_values=last_value, dones=dones[-1])
    traj = (obs, np.stack(acts), np.stack(logps), np.stack(values), rewards, dones)
    return tuple(jnp.asarray(x) for x in traj), jnp.asarray(last_value.numpy()), buf


def _update_is_sb3s(spec, ent_coef: float) -> None:  # noqa: ANN001
    """From the same weights and rollout (4 envs x 8 steps, episodes ending inside it), GAE equals SB3's buffer and
    two epochs over one full-batch minibatch (order-free) give SB3's weights after ``PPO.train()``: the surrogate,
    the clip, the value loss, the entropy bonus, the gradient-norm clip and Adam, at the first rollout's learning
    rate; and the last minibatch's loss. float32 networks on both sides. Adam's first steps are lr g / (|g| + eps)
    per weight: at SB3's eps = 1e-5 a weight whose gradient is near eps moves by 1e-3 lr for a float32 round-off of
    1e-8 in g, so the comparison runs at eps = 1e-3 (a setting both take), where it is 1e-5 lr: to 1e-4 lr."""
    T, N = 8, 4
    kwargs = {"log_std_init": -1.0, "net_arch": [64, 64], "optimizer_kwargs": {"eps": 1e-3}}
    spec = _small(spec, T, N, n_epochs=2, ent_coef=ent_coef, policy_kwargs=kwargs)
    model = _sb3_model(spec)
    net = _sb3_net(model)
    traj, last_value, buf = _rollout(model, T, N)
    hp = jax_ppo.hyper_of(spec, "test")
    adv = jax_ppo.gae(hp, traj[4], traj[3], traj[5], last_value)
    np.testing.assert_allclose(np.asarray(adv), buf.advantages, rtol=1e-5, atol=1e-6)
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(None, []))
    model.num_timesteps = T * N
    model._update_current_progress_remaining(model.num_timesteps, spec.n_timesteps)
    model.train()
    opt = jax_ppo._optimizer(hp).init(net)
    new, _, losses = jax_ppo.learn(hp, net, opt, traj, last_value, jnp.asarray(0), jax.random.key(0))
    assert losses.shape == (2, 1)
    np.testing.assert_allclose(float(losses[-1, -1]), model.logger.name_to_value["train/loss"], rtol=1e-5)
    want, lr = _sb3_net(model), model.policy.optimizer.param_groups[0]["lr"]
    assert lr == pytest.approx(4e-3 * (1 - T * N / spec.n_timesteps), rel=1e-12)
    for got_leaf, want_leaf, before in zip(jax.tree.leaves(new), jax.tree.leaves(want), jax.tree.leaves(net), strict=True):
        moved = np.abs(np.asarray(got_leaf) - np.asarray(before)).max()
        assert moved > 1e-2 * lr  # every leaf moved, by 100x the tolerance
        np.testing.assert_allclose(np.asarray(got_leaf), np.asarray(want_leaf), rtol=0, atol=1e-4 * lr)


@pytest.mark.parametrize("ent_coef", [0.0, 0.01])
def test_one_update_is_sb3_ppos_train(spec, ent_coef: float) -> None:  # noqa: ANN001
    _update_is_sb3s(spec, ent_coef)


def _unclipped(hp, net, batch, clip):  # noqa: ANN001, ANN202
    return _ORIGINAL_LOSS(hp, net, batch, 1e9)  # the ratio never clipped


def _population_std(hp, net, batch, clip):  # noqa: ANN001, ANN202
    """ppo_loss with numpy's std (ddof 0) where SB3 normalizes by torch's (ddof 1)."""
    obs, a, logp_old, adv, returns = batch
    mean, value = jax_ppo.policy(net, obs, hp.relu)
    ratio = jnp.exp(jax_ppo._log_prob(mean, net["log_std"], a) - logp_old)
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    surrogate = jnp.minimum(adv * ratio, adv * jnp.clip(ratio, 1 - clip, 1 + clip))
    entropy = jnp.sum(0.5 + 0.5 * jnp.log(2 * jnp.pi) + net["log_std"])
    return -surrogate.mean() + hp.vf_coef * jnp.mean((returns - value) ** 2) - hp.ent_coef * entropy


def _no_entropy(hp, net, batch, clip):  # noqa: ANN001, ANN202
    return _ORIGINAL_LOSS(dataclasses.replace(hp, ent_coef=0.0), net, batch, clip)


_ORIGINAL_LOSS = jax_ppo.ppo_loss


@pytest.mark.parametrize("mutant", [_unclipped, _population_std, _no_entropy], ids=lambda f: f.__name__)
def test_mutant_losses_are_caught(spec, monkeypatch, mutant) -> None:  # noqa: ANN001
    """The update comparison fails with the ratio left unclipped, the advantages normalized by the population std,
    or the entropy bonus dropped."""
    monkeypatch.setattr(jax_ppo, "ppo_loss", mutant)
    with pytest.raises(AssertionError):
        _update_is_sb3s(spec, 0.01)


def test_mutant_gae_reading_the_next_steps_end_is_caught(spec, monkeypatch) -> None:  # noqa: ANN001
    """The advantage check fails when GAE cuts the bootstrap one step late (SB3's episode_starts read as dones)."""
    T, N = 8, 4
    spec = _small(spec, T, N)
    model = _sb3_model(spec)
    traj, last_value, buf = _rollout(model, T, N)
    hp = jax_ppo.hyper_of(spec, "test")
    late = jnp.concatenate([jnp.zeros_like(traj[5][:1]), traj[5][:-1]])
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(np.asarray(jax_ppo.gae(hp, traj[4], traj[3], late, last_value)), buf.advantages, rtol=1e-5)


def test_the_networks_are_sb3s_mlp_policy(spec) -> None:  # noqa: ANN001
    """SB3's initialisation (orthogonal, its gains) in distribution, and the exported weights in an SB3 PPO model give
    its deterministic actions and values for the same observations."""
    hp = jax_ppo.hyper_of(spec, "t")
    net = jax_ppo.init_network(jax.random.key(3), hp, 16, 6)
    W = np.asarray(net["pi"][0][0])  # (16, 64): orthonormal rows, scaled by sqrt(2)
    np.testing.assert_allclose(W @ W.T, 2.0 * np.eye(16), atol=1e-5)
    head = np.asarray(net["pi"][-1][0])  # (64, 6): gain 0.01
    np.testing.assert_allclose(head.T @ head, 1e-4 * np.eye(6), atol=1e-9)
    np.testing.assert_array_equal(np.asarray(net["log_std"]), np.full(6, -1.0, np.float32))
    model = jax_ppo.load_into(_sb3_model(_small(spec, 8, 1)), jax.tree.map(np.asarray, net), 123)
    obs = np.random.default_rng(0).normal(size=(32, 16)).astype(np.float32)
    mean, value = jax_ppo.policy(net, jnp.asarray(obs))
    with torch.no_grad():
        want_value = model.policy.predict_values(torch.as_tensor(obs)).numpy()[:, 0]
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], np.clip(np.asarray(mean), -1, 1), atol=1e-6)
    np.testing.assert_allclose(np.asarray(value), want_value, rtol=1e-5, atol=1e-6)
    assert model.num_timesteps == 123


def test_the_reward_statistics_are_vecnormalizes() -> None:
    """The running variance of the discounted return, batch by batch, as SB3's RunningMeanStd."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    rng = np.random.default_rng(1)
    want, got = RunningMeanStd(shape=()), (jnp.zeros(()), jnp.ones(()), jnp.asarray(1e-4))
    for _ in range(20):
        x = rng.normal(3.0, 2.0, size=32)
        want.update(x)
        got = jax_ppo._rms_update(got, jnp.asarray(x))
    np.testing.assert_allclose([float(got[0]), float(got[1]), float(got[2])], [want.mean, want.var, want.count], rtol=1e-12)


IDENTITY = {"action_center": None, "action_scale": 1.0}  # a residual's action map (the file's is affine)


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"budget": 1.0}, "budget does not apply to --algo jax-ppo: expected 0.0, got 1.0"),
        ({"residual_bound": 1.0, **IDENTITY}, "residual_bound does not apply to --algo jax-ppo: expected 0.0, got 1.0"),
        ({"residual_action_bound": 0.2, **IDENTITY}, "residual_action_bound does not apply to --algo jax-ppo"),
        ({"train_lagged_envs": 4}, "train_lagged_envs does not apply"),
        ({"normalize": {"norm_obs": True, "norm_reward": True}}, "normalize.norm_obs: expected false"),
        ({"batch_size": 500}, "batch_size: expected a divisor of n_envs \\* n_steps = 2048"),
    ],
)
def test_settings_it_does_not_implement_are_errors(spec, override: dict, match: str) -> None:  # noqa: ANN001
    from agents.learning.hyperparams import override_hyperparams

    with pytest.raises(HyperparameterError, match=match):
        jax_ppo.hyper_of(override_hyperparams(spec, override, "t"), "t")


@pytest.mark.long
def test_train_py_trains_seeds_vmapped_and_each_run_flies_as_a_ppo_run(tmp_path: Path) -> None:
    """``--seeds 0-1``: both seeds in one process (one vmapped program, no Ray), each in train.py's run-directory
    layout (8 envs, 2 rollouts, a validation each), whose best model loads through ``policy:`` and flies the paper
    scenario; the two seeds differ; a single run's ``--resume`` is refused before any work."""
    sweep = tmp_path / "sweep"
    flags = ["--algo", "jax-ppo", "--total-timesteps", "1024", "--n-envs", "8", "--hp-overrides",
             '{"eval_freq": 512, "batch_size": 256}']  # fmt: skip
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        *flags,
        "--seeds",
        "0-1",
        "--sweep-dir",
        str(sweep),
        "--evaluate-suites",
        "none",
    ]
    env = {"SJ_GYM_JAX_CACHE": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads((sweep / "sweep_summary.json").read_text())["vmapped"] is True
    curves = []
    for seed in (0, 1):
        run = sweep / f"SyntheticJet-v0__jax-ppo__seed{seed}"
        for name in ("config.json", "model.zip", "best_model.zip", "learning_curve.csv", "train_summary.json", "COMPLETE"):
            assert (run / name).is_file(), name
        summary = json.loads((run / "train_summary.json").read_text())
        assert summary["num_timesteps"] == 1024 and summary["seeds_vmapped"] == 2 and summary["compile_s"] > 0
        config = json.loads((run / "config.json").read_text())
        assert (config["algo"], config["seed"]) == ("jax-ppo", seed)
        curves.append((run / "learning_curve.csv").read_text().splitlines())
        assert len(curves[-1]) == 3  # a header and two validations
    assert curves[0] != curves[1]

    import sj_gym
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller

    env_ = sj_gym.make(ENV_ID)
    rec = run_episode(env_, make_controller(f"policy:{sweep / 'SyntheticJet-v0__jax-ppo__seed1'}", env_), seed=0)
    assert len(rec.t) > 0 and np.isfinite(rec.e).all()
    single = [sys.executable, str(ROOT / "train.py"), *flags, "--run-dir", str(tmp_path / "run"), "--resume"]
    again = subprocess.run(single, capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    assert again.returncode != 0 and "--resume: does not apply to --algo jax-ppo" in again.stderr
