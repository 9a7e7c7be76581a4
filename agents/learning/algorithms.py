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
from dataclasses import dataclass
from typing import Any

from agents.config import CLIError

# the learners' own arguments (SB3's constructor keywords), by family
COMMON_KEYS = frozenset({"policy", "batch_size", "gamma", "learning_rate", "ent_coef", "policy_kwargs"})
ON_POLICY_KEYS = COMMON_KEYS | {"n_steps", "n_epochs", "gae_lambda", "clip_range", "vf_coef", "max_grad_norm"}
OFF_POLICY_KEYS = COMMON_KEYS | {"buffer_size", "learning_starts", "tau", "train_freq", "gradient_steps", "target_entropy"}
LSTM_KWARGS = ("lstm_hidden_size", "enable_critic_lstm", "shared_lstm")  # RecurrentPPO's MlpLstmPolicy (one LSTM layer)
CRITIC_KWARGS = ("n_critics", "n_quantiles")  # SAC's and TQC's critics (n_quantiles: TQC's)
POLICY_KWARGS = frozenset({"ortho_init", *LSTM_KWARGS, *CRITIC_KWARGS})  # those that belong to one learner only


@dataclass(frozen=True)
class Algorithm:
    """One ``--algo``: ``learner`` is ``"module:Class"`` (``extra``: the pip extra that installs it); ``keys`` the
    hyperparameters it takes, ``policy_kwargs`` those of :data:`POLICY_KWARGS` it takes; ``policy`` the SB3 policy
    name its file must use; ``residual``: it corrects the adaptive inverse (``residual_bound > 0``); ``card``: the
    learner in the model card's words; ``numeric_ent_coef``: ``ent_coef`` must be a number (no ``auto``); ``hyperparams``: the ``configs/<file>.yml``
    it reads by default when not its own name (SBX's SAC reads SB3 SAC's, as rl-zoo3's ``train_sbx``)."""

    name: str
    learner: str
    keys: frozenset[str]
    card: str
    policy: str = "MlpPolicy"
    policy_kwargs: frozenset[str] = frozenset()
    residual: bool = False
    numeric_ent_coef: bool = False
    extra: str = "train"
    hyperparams: str = ""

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


class UnknownAlgorithmError(CLIError):
    """An ``--algo`` that no entry of :data:`ALGORITHMS` holds."""


def register(algorithm: Algorithm) -> Algorithm:
    if algorithm.name in ALGORITHMS:
        raise ValueError(f"algorithms: {algorithm.name!r} is already registered ({ALGORITHMS[algorithm.name].learner})")
    if ":" not in algorithm.learner:
        raise ValueError(f"algorithms: {algorithm.name}.learner expected 'module:Class', got {algorithm.learner!r}")
    unknown = sorted(algorithm.policy_kwargs - POLICY_KWARGS)
    if unknown:
        raise ValueError(f"algorithms: {algorithm.name}.policy_kwargs expected some of {sorted(POLICY_KWARGS)}, got {unknown}")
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


_PPO = dict(learner="stable_baselines3:PPO", keys=ON_POLICY_KEYS, policy_kwargs=frozenset({"ortho_init"}), numeric_ent_coef=True)
_SAC = dict(learner="stable_baselines3:SAC", keys=OFF_POLICY_KEYS, policy_kwargs=frozenset({"n_critics"}))
_TQC = dict(
    learner="sb3_contrib:TQC", keys=OFF_POLICY_KEYS | {"top_quantiles_to_drop_per_net"}, policy_kwargs=frozenset(CRITIC_KWARGS)
)
_ON_INVERSE = " correcting the adaptive inverse"
register(Algorithm("ppo", card="SB3 PPO", **_PPO))
register(Algorithm("residual-ppo", card="SB3 PPO" + _ON_INVERSE, residual=True, **_PPO))
register(Algorithm(
    "recurrent-ppo", learner="sb3_contrib:RecurrentPPO", keys=ON_POLICY_KEYS, card="sb3-contrib RecurrentPPO",
    policy="MlpLstmPolicy", policy_kwargs=frozenset({"ortho_init", *LSTM_KWARGS}), numeric_ent_coef=True,
))  # fmt: skip
register(Algorithm("sac", card="SB3 SAC", **_SAC))
register(Algorithm("tqc", card="sb3-contrib TQC", **_TQC))
register(Algorithm("residual-sac", card="SB3 SAC" + _ON_INVERSE, residual=True, **_SAC))
register(Algorithm("residual-tqc", card="sb3-contrib TQC" + _ON_INVERSE, residual=True, **_TQC))
# SB3's SAC in JAX (sbx-rl, the `jax` extra): the same algorithm and hyperparameters, its update compiled by XLA
_SBX_SAC = {**_SAC, "learner": "sbx:SAC", "extra": "jax"}
register(Algorithm("sbx-sac", card="SBX SAC (JAX)", hyperparams="sac", **_SBX_SAC))
register(Algorithm("sbx-residual-sac", card="SBX SAC (JAX)" + _ON_INVERSE, residual=True, hyperparams="residual-sac", **_SBX_SAC))
