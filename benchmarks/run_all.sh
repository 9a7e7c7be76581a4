#!/usr/bin/env bash
# Every measurement the README quotes, then the README's generated sections from them.
# Takes about 50 minutes on a 2-core machine (the PPO runs and the suite benchmark are most of it).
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
if [ ! -f runs/SyntheticJet-v0__ppo__seed0/COMPLETE ]; then
  rm -rf runs/SyntheticJet-v0__ppo__seed0
  /usr/bin/time -v $PY train.py 2>&1 | tee results/train_default.log
fi
RUN=runs/SyntheticJet-v0__ppo__seed0
$PY evaluate.py --env-id sj_gym/SyntheticJetDisturbed-v0 --controllers ppo:$RUN,$C --figures false --out results/ppo_disturbed
$PY evaluate.py --env-id sj_gym/SyntheticJetRandomized-v0 --controllers ppo:$RUN,$C --episodes 20 --seed 20000 --figures false --out results/ppo_randomized
$PY evaluate.py --sweep all --controllers ppo:$RUN,$C --episodes 30 --seed 30000 --out results/sweep
# A policy trained on the randomized env (about 9 minutes), compared on the same episodes as above.
RRUN=runs/SyntheticJetRandomized-v0__ppo__seed0
if [ ! -f $RRUN/COMPLETE ]; then
  rm -rf $RRUN
  $PY train.py --env-id sj_gym/SyntheticJetRandomized-v0 --eval-episodes 3
fi
$PY evaluate.py --env-id sj_gym/SyntheticJetRandomized-v0 --controllers ppo:$RRUN,ppo:$RUN,adaptive-inverse,fixed-inverse,perfect-inverse --episodes 20 --seed 20000 --figures false --out results/ppo_randomized_trained
$PY evaluate.py --env-id sj_gym/SyntheticJet-v0 --controllers ppo:$RRUN,ppo:$RUN,adaptive-inverse --figures false --out results/ppo_randomized_trained_on_paper
# The benchmark over the frozen suites, with the committed reference policies (about 15 minutes).
$PY evaluate.py --suite all --out results/benchmark --controllers \
  "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse (oracle)=perfect-inverse,ppo-paper=ppo:policies/ppo/SyntheticJet-v0_1,ppo-randomized=ppo:policies/ppo/SyntheticJetRandomized-v0_1"
$PY benchmarks/update_readme.py
