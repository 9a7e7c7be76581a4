"""The benchmark: frozen suites, per-episode metrics, rliable statistics, the leaderboard, committed policies."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import sj_gym
from agents.benchmark.episodes import EpisodeRecord, episode_metrics, recovery_time
from agents.benchmark.leaderboard import pareto_front
from agents.benchmark.statistics import iqm_ci, paired_ratio, probability_of_improvement
from sj_gym import suites
from sj_gym.suites import SUITES, TEST_SEED_BASE, Episode, Suite, load_suite

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "policies" / "ppo"


@pytest.mark.parametrize("name", sorted(SUITES))
def test_suite_files_are_pinned_and_complete(name: str) -> None:
    version, digest = SUITES[name]
    path = suites.suite_path(name, version)
    assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
    suite = load_suite(name)
    assert suite.id == f"{name}-v{version}"
    assert len(suite.episodes) >= (50 if name not in ("paper", "paper-disturbed") else 1)
    assert all(ep.seed >= TEST_SEED_BASE for ep in suite.episodes)  # the test stream: no training seed reaches it
    env = suite.episodes[-1].make_env()  # every override is accepted
    obs, _ = env.reset(seed=suite.episodes[-1].seed)
    assert np.all(np.isfinite(obs))


def test_a_changed_suite_file_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    src = suites.suite_path("paper", SUITES["paper"][0])
    (tmp_path / src.name).write_bytes(src.read_bytes().replace(b"1000500000", b"1000500001"))
    monkeypatch.setattr(suites, "DATA", tmp_path)
    with pytest.raises(ValueError, match="a frozen suite never changes: give the new episode list a new version"):
        load_suite("paper")


def test_generation_reproduces_the_frozen_files() -> None:
    """The files are what the documented generator draws (randomized env with the test seeds, then the fault stream)."""
    for name, content in suites.generate().items():
        assert suites._serialize(content) == suites.suite_path(name, SUITES[name][0]).read_bytes(), name


def test_unknown_jet_episodes_are_the_randomized_env_at_their_seeds() -> None:
    rand = sj_gym.make("sj_gym/SyntheticJetRandomized-v0")
    for ep in load_suite("unknown-jets").episodes[:5]:
        env = ep.make_env()
        o1, _ = env.reset(seed=ep.seed)
        o2, _ = rand.reset(seed=ep.seed)
        np.testing.assert_array_equal(o1, o2)
        for _ in range(50):
            a = np.full(6, 0.1, np.float32)
            s1, s2 = env.step(a), rand.step(a)
            np.testing.assert_array_equal(s1[0], s2[0])
            assert s1[1] == s2[1]


def _check_conditions(episodes: dict[str, tuple], jets: tuple) -> None:
    """The four conditions on the clean episodes ``jets``: the fault suites' kinds, times and sizes, noise and lag."""
    for suite_name, check in (
        ("jet-damage", lambda f: f["kind"] == "loss" and 0.3 <= f["value"] <= 0.8),
        ("array-failure", lambda f: f["kind"] in ("dead", "stuck") and f.get("value") is None),
    ):
        kinds = set()
        for ep, base in zip(episodes[suite_name], jets, strict=True):
            faults = ep.overrides["faults"]
            assert ep.seed == base.seed and {k: v for k, v in ep.overrides.items() if k != "faults"} == base.overrides
            assert 1 <= len(faults) <= (2 if suite_name == "jet-damage" else 1)
            assert len({f["time"] for f in faults}) == 1 and 20 <= faults[0]["time"] <= 60
            assert all(check(f) for f in faults)
            kinds |= {f["kind"] for f in faults}
        assert suite_name == "jet-damage" or kinds == {"dead", "stuck"}
    for name, key, value in (("noisy-sensors", "sensor_noise", sj_gym.model.GYRO_NOISE_SIGMA),
                             ("lagged-actuators", "actuator_lag", sj_gym.model.JET_LAG_TAU)):  # fmt: skip
        assert [e.overrides for e in episodes[name]] == [{**b.overrides, key: value} for b in jets]


def test_fault_suites_follow_their_definitions() -> None:
    names = ("jet-damage", "array-failure", "noisy-sensors", "lagged-actuators")
    _check_conditions({n: load_suite(n).episodes for n in names}, load_suite("unknown-jets").episodes)


def test_validation_conditions_are_the_suites_conditions_on_validation_episodes() -> None:
    """validation_conditions() puts each in-distribution suite's condition on the validation episodes (the ones that
    select a model), with faults from a validation stream: never a test episode's jets or faults."""
    n = 40
    conditions = suites.validation_conditions(n)
    assert tuple(conditions) == suites.VALIDATION_CONDITIONS
    clean = conditions["unknown-jets"].episodes
    assert clean == suites.validation_suite(n).episodes
    assert all(suites.VALIDATION_SEED_BASE <= e.seed < TEST_SEED_BASE for c in conditions.values() for e in c.episodes)
    _check_conditions({k: v.episodes for k, v in conditions.items()}, clean)
    for name in suites.FAULT_SUITES:  # the fault draws are not the test suites' (another stream)
        test_faults = [e.overrides["faults"] for e in load_suite(name).episodes[:n]]
        assert [e.overrides["faults"] for e in conditions[name].episodes] != test_faults
    assert suites.validation_conditions(n) == conditions  # deterministic


def _record(e: np.ndarray, u: np.ndarray, dt: float = 0.5) -> EpisodeRecord:
    n = len(e)
    return EpisodeRecord(
        t=dt * np.arange(1, n + 1), e=e, x=e, xm=0 * e, v=np.full((n, 6), 3.0), u=u, ud=None,
        rewards=-dt * (e**2).sum(1), clipped=np.zeros(n, bool), terminated=False, dt=dt,
    )  # fmt: skip


def test_episode_metrics_closed_forms() -> None:
    n, dt = 100, 0.5  # 50 s; transient = first 20 steps
    e = np.zeros((n, 3))
    e[:, 0] = np.arange(n) * 0.01
    u = np.outer(np.arange(n), np.arange(1, 7)) * 0.2  # du/dt = 0.2 j / dt for array j
    m = episode_metrics(_record(e, u, dt), "c", {}, "id", 0, 0, fault_time=30.0)
    ise = dt * np.sum((np.arange(n) * 0.01) ** 2)
    assert m["ise"] == pytest.approx(ise)
    assert m["ise_transient"] == pytest.approx(dt * np.sum((np.arange(20) * 0.01) ** 2))
    assert m["ise_transient"] + m["ise_rest"] == pytest.approx(ise)
    assert m["smoothness_u"] == pytest.approx(0.2 * 3.5 / dt)  # mean of 0.2 j / dt over j = 1..6
    assert m["rms_norm_last_10s"] == pytest.approx(np.sqrt(np.mean((np.arange(80, 100) * 0.01) ** 2)))
    assert m["ise_after_fault"] == pytest.approx(dt * np.sum((np.arange(60, 100) * 0.01) ** 2))
    assert m["recovery_time_s"] is None and m["recovered"] is False  # |e| grows past the band to the end


def test_a_terminated_episode_is_charged_for_what_it_did_not_fly() -> None:
    e = np.full((40, 3), 0.1)
    rec = _record(e, np.zeros((40, 6)), dt=0.5)  # flew 20 s of a 100 s horizon
    rec.terminated, rec.horizon_s, rec.x_max = True, 100.0, 10.0
    m = episode_metrics(rec, "c", {}, "id", 0, 0, fault_time=30.0)
    assert m["ise_charged"] == pytest.approx(m["ise"] + 3 * 10.0**2 * 80.0)
    assert m["ise_after_fault_charged"] == pytest.approx(3 * 10.0**2 * 70.0)  # it ended before the fault
    assert m["rms_norm_last_10s_charged"] == pytest.approx(np.sqrt(3) * 10.0)
    assert m["recovered"] is False
    rec.terminated = False
    m = episode_metrics(rec, "c", {}, "id", 0, 0)
    assert m["ise_charged"] == m["ise"] and m["rms_norm_last_10s_charged"] == m["rms_norm_last_10s"]


def test_recovery_time_closed_form() -> None:
    t = 0.1 * np.arange(1, 101)  # 0.1 .. 10 s
    e = np.zeros((100, 3))
    e[(t > 2.0) & (t < 4.05), 1] = 0.2  # out of the band until t = 4.0
    assert recovery_time(t, e, fault_time=2.0) == pytest.approx(2.0)
    assert recovery_time(t, np.zeros((100, 3)), fault_time=2.0) == 0.0


def test_paired_ratios_pair_by_episode_and_iqm_is_the_interquartile_mean() -> None:
    rng = np.random.default_rng(0)
    base, other = rng.lognormal(size=40), rng.lognormal(size=40)
    records = [{"controller": "adaptive-inverse", "run": 0, "episode": i, "ise": base[i]} for i in range(40)]
    records += [{"controller": "x", "run": 0, "episode": i, "ise": other[i]} for i in rng.permutation(40)]
    ratio = paired_ratio(records, "x", "ise")
    np.testing.assert_allclose(ratio[0], other / base)
    cell = iqm_ci(ratio)
    assert cell["iqm"] == pytest.approx(stats.trim_mean(other / base, 0.25))  # 40 scores: exactly the middle 20
    assert cell["ci_low"] < cell["iqm"] < cell["ci_high"]
    assert iqm_ci(ratio) == cell  # reproducible
    # one run each: P(X better) is the fraction of episodes with lower ISE (ties count half)
    assert probability_of_improvement(other[None], base[None]) == pytest.approx(np.mean(other < base))


def test_pareto_front() -> None:
    pts = {"a": (1.0, 5.0), "b": (2.0, 2.0), "c": (3.0, 3.0), "d": (0.5, 9.0)}
    assert sorted(pareto_front(pts)) == ["a", "b", "d"]


def test_batched_controllers_act_like_single_ones() -> None:
    """act((N, 16)) gives the N actions act((16,)) gives, with per-episode estimates and counters."""
    from agents.controllers import make_controller

    env = sj_gym.make("sj_gym/SyntheticJetDisturbed-v0")
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 0.5, (5, 40, 16)).astype(np.float32)
    for name in (
        "adaptive-inverse",
        "augmented-inverse",
        "fixed-inverse",
        "baseline-inverse",
        f"ppo:{POLICIES / 'SyntheticJet-v0_1'}",
    ):
        batch, singles = make_controller(name, env), [make_controller(name, env) for _ in range(5)]
        batch.reset()
        for c in singles:
            c.reset()
        for k in range(40):
            a = batch.act(obs[:, k])
            np.testing.assert_array_equal(a, np.stack([c.act(obs[i, k]) for i, c in enumerate(singles)]), err_msg=name)
        for key, val in batch.diagnostics().items():
            np.testing.assert_array_equal(val, [c.diagnostics()[key] for c in singles])


def short_suite(name: str, n: int = 3) -> Suite:
    """The first ``n`` episodes of suite ``name``, 12 s each, a fault (at 29-35 s in the suites) at a tenth of its time:
    every branch of a whole episode (the fault included) at an eighth of its cost, for path-equivalence checks."""
    import dataclasses

    def short(ep: Episode) -> Episode:
        faults = [{**f, "time": f["time"] / 10} for f in ep.overrides.get("faults") or []]
        return dataclasses.replace(ep, overrides={**ep.overrides, "duration": 12.0, **({"faults": faults} if faults else {})})

    suite = load_suite(name)
    suite = dataclasses.replace(suite, episodes=tuple(short(ep) for ep in suite.episodes[:n]))
    assert all(2 < (ep.fault_time or 3) < 12 for ep in suite.episodes)
    return suite


def on_the_single_env(suite: Suite, specs: list) -> list[dict]:
    """The suite flown episode by episode on the single Gymnasium env (``run_episode``), with the records
    ``run_suite`` writes: the test-only twin of the native vector env's path, through the other env."""
    from agents.benchmark.episodes import run_episode
    from agents.controllers import make_controller

    records = []
    for spec in specs:
        for run_idx, name in enumerate(spec.runs):
            for idx, ep in enumerate(suite.episodes):
                env = ep.make_env()
                ctrl = make_controller(name, env)
                rec = run_episode(env, ctrl, ep.seed, record_estimates=False)
                m = episode_metrics(rec, ctrl.name, ctrl.diagnostics(), ep.env_id, ep.seed, idx, fault_time=ep.fault_time)
                records.append({**m, "suite": suite.id, "controller": spec.label, "run": run_idx, "run_name": name})
    return records


def without_wall(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if "wall" not in k} for r in records]


def test_a_suite_in_one_batch_equals_its_episodes_one_at_a_time() -> None:
    """The suite as one batch of the native vector env, each episode as a batch of one, and each episode on the
    single env: one kernel and row-wise controllers, so every metric is the same bits (ISE to 0, not 1e-12), in the
    same order."""
    from agents.benchmark.runner import parse_controllers, run_suite

    specs = parse_controllers(f"adaptive-inverse,fixed-inverse,perfect-inverse,ppo:{POLICIES / 'SyntheticJetRandomized-v0_1'}")
    for name in ("jet-damage", "array-failure", "noisy-sensors", "lagged-actuators"):
        suite = short_suite(name)
        batched = without_wall(run_suite(suite, specs).records)
        assert batched == without_wall(on_the_single_env(suite, specs)), name
        if name == "array-failure":
            assert batched == without_wall(run_suite(suite, specs, batch=False).records), name


def test_a_contenders_seeds_share_one_batch_and_each_gets_the_bits_it_gets_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """A row's runs of one pipeline fly stacked (run j on rows [j n, (j + 1) n)): a residual's adaptive inverse over
    every row at once, an LSTM's state per run; every record the same bits as each run flown alone, in the same order.
    Runs of another pipeline (another residual bound) get a batch of their own."""
    from agents.benchmark import runner
    from agents.controllers import make_controller

    root = ROOT / "policies"
    residual = [f"policy:{root}/residual-ppo/SyntheticJetRandomized-v0_{i}" for i in (1, 2, 3)]
    recurrent = [f"policy:{root}/recurrent-ppo/SyntheticJetRandomized-v0_{i}" for i in (1, 2)]
    rows = [runner.BoardRow("residual", tuple(residual), True), runner.BoardRow("recurrent", tuple(recurrent), True)]
    suite = short_suite("jet-damage")
    batches, suite_batch = [], runner.suite_batch
    monkeypatch.setattr(runner, "suite_batch", lambda s, repeat=1: batches.append(repeat) or suite_batch(s, repeat))
    stacked = without_wall(runner.run_suite(suite, rows).records)
    assert batches == [1, 3, 1, 2]  # each row's batch for loading, then its runs stacked
    monkeypatch.setattr(runner, "STACK_ROWS", 1)  # at most one run per batch: each run alone
    assert stacked == without_wall(runner.run_suite(suite, rows).records) and batches[4:] == [1, 1]
    venv, _, _ = runner.suite_batch(suite)
    ctrls = [make_controller(name, venv) for name in residual + recurrent]
    assert runner.stack_groups(ctrls, 10) == [[0, 1, 2], [3, 4]] and runner.stack_groups(ctrls, 2) == [[0, 1], [2], [3, 4]]
    other = make_controller(f"policy:{root}/residual-ppo-budget/SyntheticJetRandomized-v0_1", venv)
    assert other.spec != ctrls[0].spec
    assert runner.stack_groups([ctrls[0], other, ctrls[1]], 10) == [[0, 2], [1]]
    assert not make_controller("adaptive-inverse", venv).stacks_with(make_controller("adaptive-inverse", venv))


def test_a_missing_or_duplicated_record_is_an_error_not_garbage() -> None:
    from agents.benchmark.statistics import IncompleteScoresError, score_matrix

    records = [{"controller": "x", "run": r, "episode": e, "ise": float(r + e)} for r in range(2) for e in range(3)]
    np.testing.assert_array_equal(score_matrix(records, "x", "ise"), [[0, 1, 2], [1, 2, 3]])
    with pytest.raises(IncompleteScoresError, match=r"'x' has no record for run 1, episode 2"):
        score_matrix(records[:-1], "x", "ise")
    with pytest.raises(IncompleteScoresError, match=r"'x' has 2 records for run 0, episode 0"):
        score_matrix([*records, records[0]], "x", "ise")
    with pytest.raises(IncompleteScoresError, match="no records of controller 'y'"):
        score_matrix(records, "y", "ise")


def test_one_episode_has_no_ci_in_the_statistics_and_in_the_cells() -> None:
    from agents.benchmark.leaderboard import _ci
    from agents.benchmark.statistics import bootstrap_summary

    cell = iqm_ci(np.array([[0.7]]))
    assert cell == {"iqm": 0.7, "ci_low": None, "ci_high": None}
    assert _ci(cell) == "0.7 (1 episode: no CI)"
    assert "[" not in _ci(cell)
    summary = bootstrap_summary(np.array([0.3]))
    assert summary["ci95_low"] is None and summary["ci95_high"] is None
    two = iqm_ci(np.array([[0.7, 0.9]]))
    assert two["ci_low"] is not None and two["ci_low"] < two["ci_high"]


def test_bootstrap_summary_is_the_percentile_bootstrap_its_docstring_names() -> None:
    """The CI of the mean against an independent percentile bootstrap written in numpy: the same generator's 2000
    resamples (seed 0, as the function's), their means' 2.5 and 97.5 percentiles, equal to round-off; on a skewed
    sample where BCa's interval differs by far more."""
    from agents.benchmark.statistics import bootstrap_summary

    v = np.random.default_rng(0).lognormal(sigma=2.0, size=15)
    got = bootstrap_summary(v)
    means = v[np.random.default_rng(0).integers(0, len(v), (2000, len(v)))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    assert got["ci95_low"] == pytest.approx(low, rel=1e-12) and got["ci95_high"] == pytest.approx(high, rel=1e-12)
    bca = stats.bootstrap((v,), np.mean, n_resamples=20_000, method="BCa", rng=np.random.default_rng(2)).confidence_interval
    assert (
        abs(bca.high - high) > 0.15 * high and abs(bca.low - low) > 0.15 * low
    )  # the methods are distinguishable on this sample
    assert "percentile" in bootstrap_summary.__doc__ and "BCa" not in bootstrap_summary.__doc__


def test_the_targets_envelope_check_is_the_worst_suite_like_its_caption() -> None:
    from agents.benchmark.reports import findings, sections

    suites = [f"{s}-v1" for s in ("unknown-jets", "jet-damage", "array-failure", "noisy-sensors", "lagged-actuators")]
    ratio = {"iqm": 0.5, "ci_low": 0.4, "ci_high": 0.6}
    keys = ("ise_charged_ratio", "rms_norm_last_10s_charged_ratio", "control_effort_ratio", "smoothness_u_ratio")
    cells = {s: {**{k: ratio for k in keys}, "terminated": t} for s, t in zip(suites, [2, 3, 0, 0, 1], strict=True)}
    board = {"suites": suites, "cells": {"x": cells}}
    checks = {c.target: c for c in findings.target_checks(board, "x")}
    assert checks["episodes out (0)"].value == 3 and not checks["episodes out (0)"].met  # the worst suite's 3, not the sum 6
    assert checks["ISE ratio IQM (≤ 0.5)"].met and checks["its CI high (< 1)"].met and checks["effort (≤ 1)"].met
    lines = sections.targets_table(board, [{"label": "x", "n_runs": 5, "learned": True}])
    assert "| 3 ✗ |" in lines[-1].splitlines()[-1] and "episodes out: the most on one suite" in " ".join(lines)


def _board(ratios: dict[str, dict[str, float]], out: dict[str, dict[str, int]] | None = None) -> dict:
    """A leaderboard of paired ratios (label -> suite -> ISE ratio IQM; effort and smoothness 1) on 10 episodes each."""
    suites = sorted({s for r in ratios.values() for s in r})
    cell = lambda r, t: {"ise_charged_ratio": {"iqm": r, "ci_low": r, "ci_high": r}, "control_effort_ratio": {"iqm": 1.0},  # noqa: E731
                         "smoothness_u_ratio": {"iqm": 1.0}, "terminated": t, "n_episodes": 10, "n_runs": 1}  # fmt: skip
    cells = {lab: {s: cell(v, (out or {}).get(lab, {}).get(s, 0)) for s, v in r.items()} for lab, r in ratios.items()}
    controllers = [{"label": lab, "learned": lab != "adaptive-inverse", "n_runs": 1, "runs": []} for lab in ratios]
    return {"suites": suites, "cells": cells, "baseline": "adaptive-inverse", "controllers": controllers}


def test_degradation_finds_a_cliff_by_either_rule_and_calls_the_rest_graceful() -> None:
    from agents.benchmark.reports import findings

    ladder = {"unknown-jets-v1": 0.5, "ood-jets-1-v1": 0.6, "ood-jets-2-v1": 7.0, "ood-jets-3-v1": 8.0}
    noise = {"noisy-sensors-v1": 0.5, "ood-noise-1-v1": 0.5, "ood-noise-2-v1": 0.6, "ood-noise-3-v1": 0.7}
    board = _board({"x": {**ladder, **noise}}, out={"x": {"ood-noise-3-v1": 1}})  # 1 of 10: 10 %, a cliff
    d = findings.degradation(board, "x")
    assert [c.level for c in d["jets"]] == [2] and d["jets"][0].previous == 0.6  # 7.0 >= 10 x 0.6; 8.0 < 10 x 7.0
    assert [(c.level, c.out_fraction) for c in d["noise"]] == [(3, 0.1)]
    board = _board({"x": {**ladder, "ood-jets-2-v1": 5.9}, "y": ladder})
    assert findings.degradation(board, "x")["jets"] == []  # 5.9 < 6.0: graceful


def test_winners_are_the_lowest_ratio_and_the_lowest_within_effort_smoothness_and_the_envelope() -> None:
    from agents.benchmark.reports import findings

    board = _board({"adaptive-inverse": {"unknown-jets-v1": 1.0}, "a": {"unknown-jets-v1": 0.3}, "b": {"unknown-jets-v1": 0.6}},
                   out={"a": {"unknown-jets-v1": 2}})  # fmt: skip
    (w,) = findings.winners(board)
    assert (w.best, w.ratio, w.out, w.frugal, w.frugal_ratio) == ("a", 0.3, 2, "b", 0.6)


def test_ppo_is_an_alias_of_policy_with_identical_results() -> None:
    from agents.benchmark.runner import BoardRow, run_suite

    path = ROOT / "policies" / "residual-ppo" / "SyntheticJetRandomized-v0_1"
    specs = [BoardRow(p, (f"{p}:{path}",), learned=True) for p in ("policy", "ppo")]
    records = run_suite(load_suite("paper-disturbed"), specs).records
    strip = [{k: v for k, v in r.items() if k not in ("controller", "run_name", "wall_s")} for r in records]
    assert strip[0] == strip[1] and records[0]["controller"] != records[1]["controller"]


def test_a_residual_policy_flies_with_the_prior_it_trained_with() -> None:
    """Trained on the randomized env (whose prior models the disturbances), its adaptive inverse keeps that prior on
    SyntheticJet-v0 (whose prior does not): the correction was learned against that inverse."""
    from agents.controllers import make_controller

    env = sj_gym.make("sj_gym/SyntheticJet-v0")
    assert not env.unwrapped.prior.disturbance_model
    ctrl = make_controller(f"policy:{ROOT / 'policies' / 'residual-ppo' / 'SyntheticJetRandomized-v0_1'}", env)
    assert ctrl.base.prior.disturbance_model  # the randomized env's prior, not the evaluation env's
    with pytest.raises(ValueError, match=r"the policy trained with v_max = 10.0, the env has 12.0"):
        make_controller(f"policy:{ROOT / 'policies' / 'residual-ppo' / 'SyntheticJetRandomized-v0_1'}",
                        sj_gym.make("sj_gym/SyntheticJet-v0", v_max=12.0))  # fmt: skip


@pytest.mark.parametrize("name", suites.OOD_SUITES)
def test_out_of_distribution_suites_lie_beyond_the_training_distribution(name: str) -> None:
    """Each ladder level: the 50 shared jets, test seeds only, and a severity beyond the most severe the contenders
    trained on (sj_gym.suites.LADDERS; the generalist's configs/generalist.yml is the widest training mix)."""
    suite, jets = load_suite(name), load_suite("unknown-jets")
    ladder, level = name[len("ood-") :].rsplit("-", 1)
    what, unit, trained, levels = suites.LADDERS[ladder]
    assert suite.ladder == ladder and suite.severity == levels[int(level) - 1] and len(suite.episodes) == 50
    assert all(e.seed >= TEST_SEED_BASE for e in suite.episodes)
    for ep, base in zip(suite.episodes, jets.episodes, strict=True):
        o, b = ep.overrides, base.overrides
        assert ep.seed == base.seed and o["x0"] == b["x0"] and o["xm0"] == b["xm0"]
        if ladder == "noise":
            assert o["sensor_noise"] > 0.03
        elif ladder == "lag":
            assert o["actuator_lag"] > sj_gym.model.JET_LAG_TAU
        elif ladder == "loss":  # deeper than the training's 20-70 % loss, on suite.severity arrays
            assert len({f["array"] for f in o["faults"]}) == suite.severity and all(f["value"] < 0.3 for f in o["faults"])
        elif ladder == "failures":  # more than the training's one failed array
            assert len({f["array"] for f in o["faults"]}) == suite.severity >= 2
            assert {f["kind"] for f in o["faults"]} <= {"dead", "stuck"}
        elif ladder == "jets":
            np.testing.assert_allclose(o["theta1"], np.array(b["theta1"]) * suite.severity)
        else:
            np.testing.assert_allclose(o["k3"], np.array(b["k3"]) * suite.severity)
    if ladder == "jets":  # every episode has an array beyond the jets of all 50 in-distribution draws
        t1 = max(max(e.overrides["theta1"]) for e in jets.episodes)
        t2 = min(min(e.overrides["theta2"]) for e in jets.episodes)
        assert all(max(e.overrides["theta1"]) > t1 or min(e.overrides["theta2"]) < t2 for e in suite.episodes)


def test_suite_groups_and_the_out_of_distribution_block() -> None:
    assert suites.suite_names("all") == list(suites.IN_DISTRIBUTION)
    assert suites.suite_names("ood") == list(suites.OOD_SUITES)
    assert suites.suite_names("everything") == list(suites.SUITES)
    assert suites.suite_names("paper,ood")[1:] == list(suites.OOD_SUITES)
    from agents.benchmark.leaderboard import markdown
    from agents.benchmark.scoring import score

    board = score(["fixed-inverse"], "unknown-jets,ood-lag-1,ood-lag-2,ood-lag-3").board
    text = markdown(board)
    head, ood = text.split("**Out of distribution**")
    assert "ood-lag" not in head and "| fixed-inverse | " in ood
    cells = board["cells"]["fixed-inverse"]
    expected = " / ".join(f"{cells[f'ood-lag-{i}-v1']['ise_charged_ratio']['iqm']:.3g}" for i in (1, 2, 3))
    assert f"| fixed-inverse | {expected} / " in ood


@pytest.mark.parametrize("folder", sorted(f"{p.parent.name}/{p.name}" for p in (ROOT / "policies").glob("*/*") if p.is_dir()))
def test_every_committed_policy_has_its_generated_model_card(folder: str) -> None:
    from agents.learning.export import model_card

    path = ROOT / "policies" / folder
    card = (path / "README.md").read_text()
    assert card == model_card(path), "stale card: python -m agents.learning.export --cards"
    assert "training distribution" in card and "**Out of distribution**" in card and "| unknown-jets-v1 |" in card


def test_a_cards_retrain_command_is_one_train_py_accepts(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The card's hyperparameters line, run as it stands (with a short budget) from the repository root, through
    train.py's entry point in this process: its algorithm takes its file."""
    import re
    import shlex

    from agents.cli.commands import run_cli, train_main

    card = (ROOT / "policies" / "sac" / "SyntheticJetRandomized-v0_1" / "README.md").read_text()
    (command,) = re.findall(r"`(python train\.py [^`]+)`", card)
    args = shlex.split(command)[2:] + ["--total-timesteps", "64", "--run-dir", str(tmp_path / "run")]
    args += ["--compare", "false", "--progress-bar", "false"]
    monkeypatch.chdir(ROOT)  # the card names its file from the root
    assert run_cli(train_main, args) == 0
    assert json.loads((tmp_path / "run" / "config.json").read_text())["algo"] == "sac"
