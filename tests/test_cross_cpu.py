"""The pinned numbers on another CPU family: this machine computing as an AVX2 machine would (sj_gym.numeric_env).

The cases are the ones that failed on an AMD EPYC (AVX2 only) before the numerics were made portable: the adaptive
inverse's reference records and three committed policies' paper ISE (there 1e-8 and up to 2.5e-3 relative off).
"""

from __future__ import annotations

import json

import pytest

from agents.benchmark import cross_cpu, shipped_scores
from sj_gym.numeric_env import EMULATIONS, libm_fingerprint

SUITES = ["paper", "unknown-jets", "noisy-sensors", "lagged-actuators"]
POLICIES = ["ppo/SyntheticJet-v0_2", "ppo/SyntheticJet-v0_3", "residual-sac/SyntheticJetRandomized-v0_1", "recurrent-ppo/SyntheticJetRandomized-v0_1",
            "residual-ppo/SyntheticJetRandomized-v0_1"]  # fmt: skip


@pytest.mark.long
def test_pinned_numbers_reproduce_bit_for_bit_on_an_emulated_avx2_cpu() -> None:
    """Bit for bit where the emulated process gets the pinning machine's libm (an AVX-512 machine told to compute as
    AVX2); on a machine whose own glibc picks another libm (a real AVX2 EPYC), within the measured spread, as every
    pinned test there (agents.benchmark.cross_cpu.tolerance)."""
    pytest.importorskip("stable_baselines3")
    got = cross_cpu.fresh_under(EMULATIONS["x86-64-v3"], SUITES, POLICIES)
    shipped = cross_cpu.recorded(SUITES, POLICIES)
    pinned = shipped_scores.pinned_environment()["libm_fingerprint"]
    same_libm = got["libm_fingerprint"] == pinned
    for kind in cross_cpu.KINDS:
        for group, keys in cross_cpu.by_group(shipped[kind]).items():
            tol = 0.0 if same_libm else cross_cpu.tolerance(kind, pinned, group)
            assert tol is not None, (kind, group)  # none of these suites parts
            diff = {k: (got[kind][k], shipped[kind][k]) for k in keys if not cross_cpu.close(got[kind][k], shipped[kind][k], tol)}
            assert not diff, f"{kind} {group} (tolerance {tol:g}): {len(diff)} numbers moved, e.g. {list(diff.items())[:3]}"


def test_the_tolerance_is_zero_on_the_pinned_libm_and_the_measured_spread_elsewhere(monkeypatch: pytest.MonkeyPatch) -> None:
    import sj_gym.numeric_env

    spread = json.loads(cross_cpu.SPREAD.read_text())
    here = libm_fingerprint()
    assert cross_cpu.tolerance("policies", here, "ppo/SyntheticJet-v0_3") == 0.0  # the pinned libm: bit for bit
    # a real machine measured under its own fingerprint: its measurement decides (this EPYC: every number bit for bit)
    for fp, m in spread["machines"].items():
        monkeypatch.setattr(sj_gym.numeric_env, "libm_fingerprint", lambda fp=fp: fp)
        assert m["bit_for_bit"] == (m["max_relative_overall"] == {"references": 0.0, "policies": 0.0})
        assert (
            cross_cpu.tolerance("references", "not-this-libm", "unknown-jets")
            == cross_cpu.MARGIN * m["max_relative"]["references"]["unknown-jets"]
        )
    # an unmeasured libm: the emulations' spread, never LIMIT or more (a parted group has none)
    monkeypatch.setattr(sj_gym.numeric_env, "libm_fingerprint", lambda: "unmeasured")
    other = cross_cpu.tolerance("references", "not-this-libm", "unknown-jets")
    assert other == cross_cpu.MARGIN * max(e["max_relative"]["references"]["unknown-jets"] for e in spread["emulations"].values())
    assert 0 < other < 1e-3  # a measured, finite spread: a test with it still catches a changed controller
    tols = {(kind, g): cross_cpu.tolerance(kind, "not-this-libm", g) for kind in cross_cpu.KINDS
            for g in spread["emulations"]["x86-64-v2"]["max_relative"][kind]}  # fmt: skip
    parted = sorted(k for k, t in tols.items() if t is None)
    assert parted == [("references", "ood-noise-3")]  # the one suite whose episodes part (heavy noise, saturation)
    assert all(t < cross_cpu.LIMIT for t in tols.values() if t is not None)
    v3 = spread["emulations"]["x86-64-v3"]
    assert v3["bit_for_bit"] and v3["libm_fingerprint"] == spread["pinned_libm_fingerprint"]
    assert set(v3["max_relative"]["policies"]) == set(cross_cpu.committed_policies())  # every committed policy measured
    with pytest.raises(ValueError, match="expected a kind from"):
        cross_cpu.tolerance("scores", here, "paper")
    with pytest.raises(ValueError, match="no measured spread for references 'nope'"):
        cross_cpu.tolerance("references", "not-this-libm", "nope")


def test_a_parted_suite_is_compared_by_its_statistics_and_a_moved_statistic_fails() -> None:
    """ood-noise-3 under another libm: the IQMs within a quarter of their CI's width; a 10 % shift of every episode's
    ISE is caught."""
    shipped = shipped_scores.load("ood-noise-3")
    same = cross_cpu.stable_statistics(shipped, shipped)
    assert all(a == b and allowed > 0 for a, b, allowed in same.values())
    moved = [{**r, "ise_charged": 1.1 * r["ise_charged"]} for r in shipped]
    a, b, allowed = cross_cpu.stable_statistics(shipped, moved)["ise_charged"]
    assert abs(a - b) > allowed
