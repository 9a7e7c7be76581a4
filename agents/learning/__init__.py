"""Learning contenders: the algorithms (one registry, :mod:`~agents.learning.algorithms`), their hyperparameter files
(:mod:`~agents.learning.hyperparams`), training envs (:mod:`~agents.learning.envs`), one training run
(:mod:`~agents.learning.training`), Ray Tune sweeps of runs (:mod:`~agents.learning.tuning`), a learned policy as a
controller (:mod:`~agents.learning.policy`, with its batch-independent forward pass :mod:`~agents.learning.forward`),
export and model cards (:mod:`~agents.learning.export`) and offline datasets (:mod:`~agents.learning.datasets`)."""

from agents.controllers.registry import register

# a learned policy as a controller: this layer's loader, registered here (the controllers' registry names no upper layer)
register("policy:", "agents.learning.policy:PolicyController.load", "policy", "a learned policy: a train.py run folder")
register(
    "ppo:",
    "agents.learning.policy:PolicyController.load",
    "policy",
    "legacy alias of policy: (same results), kept because committed results name their rows with it",
)
