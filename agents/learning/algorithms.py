"""The learning-algorithm registry (rl-zoo3's ``ALGOS``): every ``--algo`` in one table.

An entry holds the name, the learner class (an entry point, imported when a run needs it), the hyperparameter keys
that learner takes, what the model card says, and what it controls: the jets directly or, as a residual, a
correction of the adaptive inverse. Training, loading a committed policy, the model cards and the hyperparameter
checks all read this table, so a new algorithm is one :func:`register` call (and its ``configs/<name>.yml``).

Every learned policy is evaluated through :mod:`agents.learning.forward`, a compiled forward pass whose actions do
not depend on the batch size; a policy whose structure it does not know is an error when loaded, never a fallback to
``predict()``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from agents.errors import InputError
from agents.learning.schema import Bool, Choice, Int, Key, Layers, Nested, Number, Text, merge


def _learner_number(lo: float | None = None, hi: float | None = None, lo_open: bool = False, words: str = "") -> Number:
    """A learner's number: checked, and handed to SB3 as the file wrote it."""
    return Number(lo, hi, lo_open, words=words, as_float=False)


# The learners' own arguments (SB3's constructor keywords), each declared once with its kind, by family; an entry
# takes a family's keys plus its ``policy_kwargs`` (:func:`policy_kwargs_key`).
COMMON_KEYS = merge((
    Key("policy", Text(), "the SB3 policy class (the entry's ``policy``)"),
    Key("batch_size", Int(1), "minibatch size"),
    Key("gamma", _learner_number(0, 1), "discount factor"),
    Key("learning_rate", _learner_number(0, lo_open=True, words="lin"), "Adam's step size (``lin_<x>``: decays to 0)"),
))  # fmt: skip
ON_POLICY_KEYS = merge(COMMON_KEYS, (
    Key("n_steps", Int(1), "rollout steps per env between updates"),
    Key("n_epochs", Int(1), "passes over each rollout"),
    Key("gae_lambda", _learner_number(0, 1), "GAE's lambda"),
    Key("clip_range", _learner_number(0, lo_open=True, words="lin"), "PPO's ratio clip (``lin_<x>``: decays to 0)"),
    Key("ent_coef", _learner_number(0), "entropy bonus"),
    Key("vf_coef", _learner_number(0), "value loss weight"),
    Key("max_grad_norm", _learner_number(0, lo_open=True), "gradient clip"),
))  # fmt: skip
OFF_POLICY_KEYS = merge(COMMON_KEYS, (
    Key("buffer_size", Int(1), "replay buffer size"),
    Key("learning_starts", Int(0), "steps before the first update"),
    Key("tau", _learner_number(0, 1, lo_open=True), "target network's soft update rate"),
    Key("train_freq", Int(1), "env steps between updates"),
    Key("gradient_steps", Int(1), "updates per train_freq"),
    Key("ent_coef", _learner_number(0, words="auto"), "entropy weight (``auto``, ``auto_<initial>``: learned)"),
    Key("target_entropy", _learner_number(words="auto"), "the learned entropy weight's target"),
))  # fmt: skip
TQC_KEYS = merge(OFF_POLICY_KEYS, (Key("top_quantiles_to_drop_per_net", Int(0), "TQC's truncated quantiles per critic"),))
# policy_kwargs: those every learner takes, and those of one learner only
SHARED_POLICY_KWARGS = (
    Key("net_arch", Layers(), "hidden layer widths (one list, or ``{pi: [...], vf: [...]}``)"),
    Key("log_std_init", Number(as_float=False), "initial log standard deviation of the actions"),
    Key("activation_fn", Choice(("tanh", "relu")), "hidden activation"),
    Key("squash_output", Bool(), "tanh-squashed actions"),
    Key(
        "optimizer_kwargs",
        Nested(
            (Key("fused", Bool(), "torch's fused CPU Adam"), Key("eps", Number(0, lo_open=True, as_float=False), "Adam's eps"))
        ),
        "Adam's keywords",
    ),
)
ORTHO_INIT = Key("ortho_init", Bool(), "orthogonal initialisation (on-policy learners)")
LSTM_KWARGS = (  # RecurrentPPO's MlpLstmPolicy (one LSTM layer)
    Key("lstm_hidden_size", Int(1), "LSTM width"),
    Key("enable_critic_lstm", Bool(), "the critic has its own LSTM"),
    Key("shared_lstm", Bool(), "actor and critic share one LSTM"),
)
N_CRITICS = Key("n_critics", Int(1), "critics (SAC, TQC)")
N_QUANTILES = Key("n_quantiles", Int(1), "quantiles per critic (TQC)")


def policy_kwargs_key(*own: Key) -> Key:
    """``policy_kwargs`` as a learner takes it: the shared keys and ``own``."""
    return Key("policy_kwargs", Nested((*SHARED_POLICY_KWARGS, *own)), "the policy network's keywords")


@dataclass(frozen=True)
class Algorithm:
    """One ``--algo``: ``learner`` is ``"module:Class"`` (``extra``: the pip extra that installs it); ``keys`` the
    learner's arguments it takes, each with its kind (a family's: :data:`ON_POLICY_KEYS`, :data:`OFF_POLICY_KEYS`,
    :data:`TQC_KEYS`, or keys of its own), ``policy_kwargs`` its own ``policy_kwargs`` beyond
    :data:`SHARED_POLICY_KWARGS`; ``policy`` the SB3 policy name its file must use; ``residual``: it corrects the
    adaptive inverse (``residual_bound`` or ``residual_action_bound`` > 0); ``card``: the learner in the model card's
    words; ``hyperparams``: the ``configs/<file>.yml`` it reads by default when not its own name (SBX's SAC reads SB3
    SAC's, as rl-zoo3's ``train_sbx``); ``trainer``: a trainer of :data:`agents.learning.training.TRAINERS` that trains
    in place of the learner's ``learn`` (``"jax"``: PPO compiled with the env's JAX twin), the learner class then only
    holding and loading its models."""

    name: str
    learner: str
    keys: Mapping[str, Key]
    card: str
    policy: str = "MlpPolicy"
    policy_kwargs: tuple[Key, ...] = ()
    residual: bool = False
    extra: str = "train"
    hyperparams: str = ""
    trainer: str = ""

    @property
    def schema(self) -> dict[str, Key]:
        """Every learner key this algorithm takes, ``policy_kwargs`` included, name -> key."""
        return merge(self.keys, (policy_kwargs_key(*self.policy_kwargs),))

    @property
    def hyperparams_name(self) -> str:
        """The stem of its committed hyperparameter file, ``configs/<stem>.yml``."""
        return self.hyperparams or self.name

    @property
    def family(self) -> str:
        """The learner class's name, lower case (``ppo``, ``recurrentppo``, ``sac``, ``tqc``)."""
        return self.learner.rpartition(":")[2].lower()

    def activation(self, name: str) -> Any:
        """The activation ``name`` (``tanh`` or ``relu``) as this learner's framework takes it: a torch module class,
        or a Flax function for SBX's."""
        if self.learner.startswith("sbx:"):
            import flax.linen as nn

            return {"tanh": nn.tanh, "relu": nn.relu}[name]
        import torch

        return {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[name]

    def learner_class(self) -> Any:
        """The SB3 class that trains and loads this algorithm's models."""
        module, _, name = self.learner.partition(":")
        try:
            return getattr(importlib.import_module(module), name)
        except ImportError:
            raise ImportError(f'--algo {self.name} needs {module}: pip install -e ".[{self.extra}]"') from None


ALGORITHMS: dict[str, Algorithm] = {}


class UnknownAlgorithmError(InputError):
    """An ``--algo`` that no entry of :data:`ALGORITHMS` holds."""


def register(algorithm: Algorithm) -> Algorithm:
    if algorithm.name in ALGORITHMS:
        raise ValueError(f"algorithms: {algorithm.name!r} is already registered ({ALGORITHMS[algorithm.name].learner})")
    if ":" not in algorithm.learner:
        raise ValueError(f"algorithms: {algorithm.name}.learner expected 'module:Class', got {algorithm.learner!r}")
    bad = [k for k, v in algorithm.keys.items() if not isinstance(v, Key) or v.name != k]
    if bad or "policy_kwargs" in algorithm.keys:
        raise ValueError(
            f"algorithms: {algorithm.name}.keys expected a mapping name -> Key of that name, without policy_kwargs "
            f"(its own go in policy_kwargs), got {bad or ['policy_kwargs']}"
        )
    ALGORITHMS[algorithm.name] = algorithm
    return algorithm


def unregister(name: str) -> None:
    """Remove an entry (a test's toy algorithm)."""
    ALGORITHMS.pop(name)


def algorithm(name: str, flag: str = "--algo") -> Algorithm:
    """The entry of ``name``; an unknown name is an error listing the registered ones."""
    if name not in ALGORITHMS:
        raise UnknownAlgorithmError(f"{flag}: expected one of {list(ALGORITHMS)}, got {name!r}")
    return ALGORITHMS[name]


_PPO = dict(learner="stable_baselines3:PPO", keys=ON_POLICY_KEYS, policy_kwargs=(ORTHO_INIT,))
_SAC = dict(learner="stable_baselines3:SAC", keys=OFF_POLICY_KEYS, policy_kwargs=(N_CRITICS,))
_TQC = dict(learner="sb3_contrib:TQC", keys=TQC_KEYS, policy_kwargs=(N_CRITICS, N_QUANTILES))
_ON_INVERSE = " correcting the adaptive inverse"
register(Algorithm("ppo", card="SB3 PPO", **_PPO))
register(Algorithm("residual-ppo", card="SB3 PPO" + _ON_INVERSE, residual=True, **_PPO))
register(Algorithm(
    "recurrent-ppo", learner="sb3_contrib:RecurrentPPO", keys=ON_POLICY_KEYS, card="sb3-contrib RecurrentPPO",
    policy="MlpLstmPolicy", policy_kwargs=(ORTHO_INIT, *LSTM_KWARGS),
))  # fmt: skip
register(Algorithm("sac", card="SB3 SAC", **_SAC))
register(Algorithm("tqc", card="sb3-contrib TQC", **_TQC))
register(Algorithm("residual-sac", card="SB3 SAC" + _ON_INVERSE, residual=True, **_SAC))
register(Algorithm("residual-tqc", card="sb3-contrib TQC" + _ON_INVERSE, residual=True, **_TQC))
# SB3's SAC in JAX (sbx-rl, the `jax` extra): the same algorithm and hyperparameters, its update compiled by XLA
_SBX_SAC = {**_SAC, "learner": "sbx:SAC", "extra": "jax"}
register(Algorithm("sbx-sac", card="SBX SAC (JAX)", hyperparams="sac", **_SBX_SAC))
register(Algorithm("sbx-residual-sac", card="SBX SAC (JAX)" + _ON_INVERSE, residual=True, hyperparams="residual-sac", **_SBX_SAC))
# PPO in JAX, compiled with the env's twin into one program (agents.learning.jax_ppo): ppo's task and file, saved
# as SB3 PPO models (so loaded, flown and exported as ppo's)
register(Algorithm(
    "jax-ppo", card="PPO in JAX, trained inside the env's JAX twin (saved as SB3 PPO)", hyperparams="ppo",
    trainer="jax", **_PPO,
))  # fmt: skip
