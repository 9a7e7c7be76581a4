#!/usr/bin/env bash
# Every measurement the README quotes, then the README's generated sections from them.
# Takes about 4 hours on a 2-core machine (the contenders' seeds are most of it).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python}
C=adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse
$PY evaluate.py --env-id sj_gym/SyntheticJet-v0 --controllers $C --out results/paper
$PY evaluate.py --env-id sj_gym/SyntheticJetDisturbed-v0 --controllers $C --out results/paper_disturbed
$PY evaluate.py --env-id sj_gym/SyntheticJet-v0 --controllers $C --env-kwargs '{"dt": 0.001}' --figures false --out results/paper_dt0.001
$PY evaluate.py --env-id sj_gym/SyntheticJetDisturbed-v0 --controllers $C --env-kwargs '{"dt": 0.001}' --figures false --out results/paper_disturbed_dt0.001
$PY benchmarks/bench_accuracy.py
$PY benchmarks/bench_step.py
$PY benchmarks/bench_vector.py
$PY benchmarks/bench_reproduction.py
$PY benchmarks/bench_memory.py
$PY benchmarks/bench_ppo.py
$PY benchmarks/bench_render.py
$PY benchmarks/bench_startup.py
$PY benchmarks/bench_suites.py
$PY benchmarks/bench_obs_clipping.py
if [ ! -f runs/SyntheticJet-v0__ppo__seed0/COMPLETE ]; then
  rm -rf runs/SyntheticJet-v0__ppo__seed0
  /usr/bin/time -v $PY train.py 2>&1 | tee results/train_default.log
fi
RUN=runs/SyntheticJet-v0__ppo__seed0
$PY evaluate.py --env-id sj_gym/SyntheticJetDisturbed-v0 --controllers ppo:$RUN,$C --figures false --out results/ppo_disturbed
$PY evaluate.py --env-id sj_gym/SyntheticJetRandomized-v0 --controllers ppo:$RUN,$C --episodes 20 --seed 20000 --figures false --out results/ppo_randomized
$PY evaluate.py --sweep all --controllers ppo:$RUN,$C --episodes 30 --seed 30000 --out results/sweep
# The default over 5 seeds on Ray Tune, every trial's best policy then on the suites (the seeds section).
[ -f runs/sweep__SyntheticJet-v0__seeds0-4/sweep_summary.json ] || $PY train.py --seeds 0-4
$PY benchmarks/bench_learners.py
$PY benchmarks/bench_statistics.py
$PY evaluate.py --suite all --out results/third-party --controllers \
  lqr-fixed=examples/lqr_factory.py:LQRFixedInverse,cleanrl=examples/cleanrl_actor.py:actor,torchrl=examples/torchrl_policy.py:policy
# The learned contenders (agents.learning.contenders: label algo hyperparams env-id folder seeds), two trainings at a
# time, each pinned to its own core (xargs' slot 0 or 1: JAX's XLA would otherwise spread one run over both cores;
# --torch-threads 1 keeps torch's to one): each seed trains to runs/contenders/<contender>/seed<s> (model selection on
# the validation episodes) and is exported to policies/<folder>/<EnvName>_<s+1>, the committed folders the
# leaderboard reads.
CONTENDERS=$($PY -m agents.learning.contenders)
echo "$CONTENDERS" | while read -r name algo hp env folder seeds; do
  for s in $(seq 0 $((seeds - 1))); do
    d=runs/contenders/$name/seed$s
    [ -f $d/COMPLETE ] && continue
    rm -rf $d
    echo "--algo $algo --hyperparams $hp --env-id $env --seed $s --run-dir $d"
  done
done | xargs -P 2 -L 1 --process-slot-var=SLOT sh -c 'exec taskset -c "$SLOT" "$0" train.py --compare false --torch-threads 1 "$@"' "$PY"
echo "$CONTENDERS" | while read -r name algo hp env folder seeds; do
  for s in $(seq 0 $((seeds - 1))); do
    $PY -m agents.learning.export runs/contenders/$name/seed$s "policies/$folder/${env#sj_gym/}_$((s + 1))"
  done
done
# The benchmark over every suite, in and out of distribution: the classical controllers and every committed seed of
# every contender (committed paths only).
P=policy:policies
$PY evaluate.py --suite everything --jobs 2 --out results/committed --controllers \
  "adaptive-inverse,tuned-adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse (oracle)=perfect-inverse,ppo-paper=$P/ppo/SyntheticJet-v0_*,generalist-ppo=$P/ppo/SyntheticJetRandomized-v0_*,residual-ppo=$P/residual-ppo/*,residual-ppo-augmented=$P/residual-ppo-augmented/*,residual-ppo-action=$P/residual-ppo-action/*,recurrent-ppo=$P/recurrent-ppo/*,residual-sac=$P/residual-sac/*,sac=$P/sac/*,sbx-sac=$P/sbx-sac/*,jax-ppo=$P/jax-ppo/*,ppo-budget=$P/ppo-budget/*,residual-ppo-budget=$P/residual-ppo-budget/*"
# Each contender's time to quality from its committed curves, beside the limit probe (the retrained ppo-paper and
# generalist-ppo rows: bench_time_to_quality.py --train --contenders ppo-paper --seeds 0-9, one run at a time).
$PY benchmarks/bench_time_to_quality.py
$PY benchmarks/update_readme.py
# The model cards quote the committed leaderboard (docs/data/committed_leaderboard.json, just refreshed).
$PY -m agents.learning.export --cards
$PY benchmarks/update_readme.py
