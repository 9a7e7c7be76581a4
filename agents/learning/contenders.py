"""The learned contenders (the leaderboard's learned rows): what each one trains and where its committed seeds live.

A contender is an ``--algo`` with a committed hyperparameter file on one env id; its seeds are committed as
``policies/<folder>/<EnvName>_<seed + 1>`` (rl-trained-agents' layout, :mod:`agents.learning.export`).
``benchmarks/run_all.sh`` trains and exports every contender from this table
(``python -m agents.learning.contenders`` prints it, one line each) and
``benchmarks/bench_time_to_quality.py`` times each one to its quality.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from agents.errors import InputError


@dataclass(frozen=True)
class Contender:
    """``label`` (the leaderboard row), ``algo`` (:data:`agents.learning.algorithms.ALGORITHMS`), ``hyperparams``
    (``configs/<file>``), ``env_id`` (the training env) and ``folder`` (``policies/<folder>/``); ``seeds``: the
    training seeds committed, ``range(seeds)``."""

    label: str
    algo: str
    hyperparams: str
    env_id: str
    folder: str
    seeds: int

    @property
    def env_name(self) -> str:
        return self.env_id.split("/")[-1]

    def policy_dir(self, seed: int, root: Path = Path("policies")) -> Path:
        """Where training seed ``seed`` is committed (``<EnvName>_<seed + 1>``)."""
        return Path(root) / self.folder / f"{self.env_name}_{seed + 1}"

    @property
    def glob(self) -> str:
        """The leaderboard's ``policy:`` pattern for every committed seed."""
        return f"policies/{self.folder}/{self.env_name}_*"


CONTENDERS: dict[str, Contender] = {}


def register(contender: Contender) -> Contender:
    if contender.label in CONTENDERS:
        raise ValueError(f"contenders: {contender.label!r} is already registered")
    CONTENDERS[contender.label] = contender
    return contender


def contender(label: str, flag: str = "--contenders") -> Contender:
    if label not in CONTENDERS:
        raise InputError(f"{flag}: expected one of {list(CONTENDERS)}, got {label!r}")
    return CONTENDERS[label]


_R = "sj_gym/SyntheticJetRandomized-v0"
register(Contender("ppo-paper", "ppo", "configs/ppo.yml", "sj_gym/SyntheticJet-v0", "ppo", 10))
register(Contender("generalist-ppo", "ppo", "configs/generalist.yml", _R, "ppo", 10))
register(Contender("residual-ppo", "residual-ppo", "configs/residual-ppo.yml", _R, "residual-ppo", 10))
register(
    Contender("residual-ppo-augmented", "residual-ppo", "configs/residual-ppo-augmented.yml", _R, "residual-ppo-augmented", 10)
)
register(Contender("residual-ppo-action", "residual-ppo", "configs/residual-ppo-action.yml", _R, "residual-ppo-action", 10))
register(Contender("recurrent-ppo", "recurrent-ppo", "configs/recurrent-ppo.yml", _R, "recurrent-ppo", 10))
register(Contender("residual-sac", "residual-sac", "configs/residual-sac.yml", _R, "residual-sac", 10))
register(Contender("sac", "sac", "configs/sac.yml", _R, "sac", 10))
register(Contender("sbx-sac", "sbx-sac", "configs/sac.yml", _R, "sbx-sac", 10))  # the same recipe, in JAX (sbx-rl)
# ppo-paper's recipe, PPO compiled with the env's JAX twin (agents/learning/jax_ppo.py)
register(Contender("jax-ppo", "jax-ppo", "configs/ppo.yml", "sj_gym/SyntheticJet-v0", "jax-ppo", 10))
# at the paper controller's actuator budget (agents/learning/budget.py): from scratch, and the residual
register(Contender("ppo-budget", "ppo", "configs/ppo-budget.yml", _R, "ppo-budget", 10))
register(Contender("residual-ppo-budget", "residual-ppo", "configs/residual-ppo-budget.yml", _R, "residual-ppo-budget", 10))


def main(argv: list[str] | None = None) -> None:
    """Print ``label algo hyperparams env_id folder seeds`` per contender (what run_all.sh loops over)."""
    if argv if argv is not None else sys.argv[1:]:
        raise SystemExit("usage: python -m agents.learning.contenders (no arguments)")
    for c in CONTENDERS.values():
        print(c.label, c.algo, c.hyperparams, c.env_id, c.folder, c.seeds)


if __name__ == "__main__":
    main()
