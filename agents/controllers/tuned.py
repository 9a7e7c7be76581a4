"""The paper's adaptive inverse with tuned adaptation gains and Lyapunov weights: another point of the same design.

What is tuned, and why the proof stands. The paper's argument (Eqs. 15-20) takes the reference model
``A_m = A - B K1`` (Eq. 13; K1 from the CARE with Q1 = I, R = 0.5 I) as given and then needs only:

* ``gamma1, gamma2, gamma3 > 0``: they weight the parameter errors in Eq. 18's V and cancel in V' (Eq. 20);
* ``P = P^T > 0`` solving Eq. 15, ``P A_m + A_m^T P = -Q``, for some ``Q = Q^T > 0`` (A_m Hurwitz gives one for each Q).

Under the paper's assumptions (the lower bounds theta^a <= theta*, assumption (7) and no saturation: the command
``u_d`` in the inverse's reach), every such choice gives ``V' <= -e^T Q e`` (with the projection's extra
non-positive terms), so ``e`` is square integrable and the estimates bounded, whatever the values. Tuning them
changes the transient, never the guarantee. K1 and k2 are not tuned: they define the reference model that x_m
follows in the env, and another K1 would track another model. Here ``Q = diag(q)``, q > 0, and P comes from
:func:`sj_gym.portable.lyapunov` (one order of operations: the same bits on every machine).

The values are data, ``tuned_gains.json`` beside this module, written by :mod:`agents.benchmark.gain_search` from the
validation episodes only (never a test episode), with the search's provenance. ``tests/test_tuned.py`` checks the
Lyapunov identity for them, and that a mutant P (not solving Eq. 15) breaks it.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from agents.controllers.adaptive_inverse import AdaptiveInverseController
from sj_gym import portable
from sj_gym._validation import SJGymValueError
from sj_gym.model import N_STATES, ControlDesign, Prior

TUNED_GAINS = Path(__file__).with_name("tuned_gains.json")
GAIN_NAMES = ("gamma1", "gamma2", "gamma3")


def tuned_prior(prior: Prior, gamma1: float, gamma2: float, gamma3: float, q: Any) -> Prior:
    """``prior`` with other adaptation gains and ``P`` solving Eq. 15 for ``Q = diag(q)``; K1, k2, A_m unchanged."""
    for name, val in zip(GAIN_NAMES, (gamma1, gamma2, gamma3), strict=True):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not (np.isfinite(val) and val > 0):
            raise SJGymValueError(f"{name}: expected a finite number > 0 (Eq. 18 weights the errors by 1/{name}), got {val!r}")
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (N_STATES,) or not np.all(np.isfinite(q) & (q > 0)):
        raise SJGymValueError(f"q: expected {N_STATES} finite numbers > 0 (Q = diag(q) positive definite), got {q.tolist()}")
    P = portable.lyapunov(prior.reference_model.T, -np.diag(q))
    P = 0.5 * (P + P.T)
    if not np.all(np.linalg.eigvalsh(P) > 0):  # A_m Hurwitz and Q > 0 give P > 0: a check, not an assumption
        raise SJGymValueError(
            f"P: expected positive definite for Q = diag({q.tolist()}), got eigenvalues {np.linalg.eigvalsh(P)}"
        )
    design = ControlDesign(K1=prior.design.K1, k2=prior.design.k2, P=P, P1=prior.design.P1)
    return dataclasses.replace(prior, gamma1=float(gamma1), gamma2=float(gamma2), gamma3=float(gamma3), design=design)


def load_gains(path: Path = TUNED_GAINS) -> dict[str, Any]:
    """The committed tuned values: ``{"gamma1", "gamma2", "gamma3", "q"}``."""
    data = json.loads(Path(path).read_text())
    return {k: data["gains"][k] for k in (*GAIN_NAMES, "q")}


class TunedAdaptiveInverseController(AdaptiveInverseController):
    """The adaptive inverse at the committed tuned gains (``tuned_gains.json``), or at ``gains`` if given."""

    name = "tuned-adaptive-inverse"

    def __init__(self, prior: Prior, gains: dict[str, Any] | None = None) -> None:
        self.gains = dict(gains if gains is not None else load_gains())
        super().__init__(tuned_prior(prior, **self.gains))
