"""The pinned numbers on another CPU family: this machine computing as an AVX2 machine would (sj_gym.numeric_env).

The cases are the ones that failed on an AMD EPYC (AVX2 only) before the numerics were made portable: the adaptive
inverse's reference records and three committed policies' paper ISE (there 1e-8 and up to 2.5e-3 relative off).
"""

from __future__ import annotations

import json

import pytest

from agents.benchmark import cross_cpu, references
from sj_gym.numeric_env import EMULATIONS, libm_fingerprint

SUITES = ["paper", "unknown-jets", "noisy-sensors", "lagged-actuators"]
POLICIES = ["ppo/SyntheticJet-v0_2", "ppo/SyntheticJet-v0_3", "sac/SyntheticJetRandomized-v0_1", "recurrent-ppo/SyntheticJetRandomized-v0_1",
            "residual-ppo/SyntheticJetRandomized-v0_1"]  # fmt: skip


def test_pinned_numbers_reproduce_bit_for_bit_on_an_emulated_avx2_cpu() -> None:
    pytest.importorskip("stable_baselines3")
    got = cross_cpu.fresh_under(EMULATIONS["x86-64-v3"], SUITES, POLICIES)
    shipped = cross_cpu.recorded(SUITES, POLICIES)
    assert got["libm_fingerprint"] == references.pinned_environment()["libm_fingerprint"]
    for kind in cross_cpu.KINDS:
        diff = {k: (got[kind][k], v) for k, v in shipped[kind].items() if got[kind][k] != v}
        assert not diff, f"{kind}: {len(diff)} numbers moved, e.g. {list(diff.items())[:3]}"


def test_the_tolerance_is_zero_on_the_pinned_libm_and_the_measured_spread_elsewhere() -> None:
    spread = json.loads(cross_cpu.SPREAD.read_text())
    here = libm_fingerprint()
    assert cross_cpu.tolerance("policies", here, "ppo/SyntheticJet-v0_3") == 0.0
    other = cross_cpu.tolerance("references", "not-this-libm", "unknown-jets")
    assert other == cross_cpu.MARGIN * max(e["max_relative"]["references"]["unknown-jets"] for e in spread["emulations"].values())
    assert 0 < other < 1e-3  # a measured, finite spread: a test with it still catches a changed controller
    v3 = spread["emulations"]["x86-64-v3"]
    assert v3["bit_for_bit"] and v3["libm_fingerprint"] == spread["pinned_libm_fingerprint"]
    assert set(v3["max_relative"]["policies"]) == set(cross_cpu.committed_policies())  # every committed policy measured
    with pytest.raises(ValueError, match="expected a kind from"):
        cross_cpu.tolerance("scores", here, "paper")
    with pytest.raises(ValueError, match="no measured spread for references 'nope'"):
        cross_cpu.tolerance("references", "not-this-libm", "nope")
