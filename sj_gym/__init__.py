"""sj_gym: Gymnasium environments for flight control with synthetic jet actuator arrays.

``gymnasium.make("sj_gym:sj_gym/SyntheticJet-v0")`` works from code that never imported
this package: Gymnasium imports the module before the id, and registration happens here.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from sj_gym.model import (
    BASELINE_JET,
    ControlDesign,
    Jet,
    Plant,
    Prior,
    Randomization,
    Reference,
    Truth,
    array_parameters,
    design_control,
    eq36_reference,
    make_reference,
    sines_reference,
    step_reference,
)
from sj_gym.scenarios import SCENARIOS, Scenario, get_scenario, with_overrides

__version__ = "0.16.0"  # pyproject.toml and CHANGELOG.md say the same (tests/test_packaging.py)

# id -> (scenario name, duration in s)
ENV_IDS = {
    "sj_gym/SyntheticJet-v0": "paper",
    "sj_gym/SyntheticJetDisturbed-v0": "paper_disturbed",
    "sj_gym/SyntheticJetRandomized-v0": "randomized",
}

for _id, _scenario in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="sj_gym.env:SyntheticJetEnv",
            vector_entry_point="sj_gym.vector:SyntheticJetVectorEnv",
            max_episode_steps=get_scenario(_scenario).max_episode_steps,
            kwargs={"scenario": _scenario},
        )


def make(env_id: str, **kwargs):  # noqa: ANN201 - returns a gymnasium.Env
    """``gymnasium.make`` with the time limit derived from the (possibly overridden) dt and duration.

    ``gymnasium.make(id, dt=0.001)`` would keep the registered 10 000 steps (10 s at
    dt = 0.001); this helper keeps the scenario's duration instead.
    """
    import gymnasium as gym

    spec = gym.spec(env_id)
    params = {k: v for k, v in kwargs.items() if k != "render_mode"}
    scenario = with_overrides(spec.kwargs.get("scenario", "paper"), **params)
    return gym.make(env_id, max_episode_steps=scenario.max_episode_steps, **kwargs)


__all__ = [
    "BASELINE_JET",
    "ENV_IDS",
    "SCENARIOS",
    "ControlDesign",
    "Jet",
    "Plant",
    "Prior",
    "Randomization",
    "Reference",
    "Scenario",
    "Truth",
    "array_parameters",
    "design_control",
    "eq36_reference",
    "get_scenario",
    "make",
    "make_reference",
    "sines_reference",
    "step_reference",
    "with_overrides",
]
