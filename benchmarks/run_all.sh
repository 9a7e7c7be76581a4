#!/usr/bin/env bash
# Every measurement the README quotes, then the README's generated sections from them.
# Takes about 1.5 hours on a 2-core machine (the PPO runs and the contenders' seeds are most of it).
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
# A policy trained on the randomized env (about 9 minutes), compared on the same episodes as above.
RRUN=runs/SyntheticJetRandomized-v0__ppo__seed0
if [ ! -f $RRUN/COMPLETE ]; then
  rm -rf $RRUN
  $PY train.py --env-id sj_gym/SyntheticJetRandomized-v0 --eval-episodes 3
fi
$PY evaluate.py --env-id sj_gym/SyntheticJetRandomized-v0 --controllers ppo:$RRUN,ppo:$RUN,adaptive-inverse,fixed-inverse,perfect-inverse --episodes 20 --seed 20000 --figures false --out results/ppo_randomized_trained
$PY evaluate.py --env-id sj_gym/SyntheticJet-v0 --controllers ppo:$RRUN,ppo:$RUN,adaptive-inverse --figures false --out results/ppo_randomized_trained_on_paper
# The learned contenders (issue 10): residual PPO over 5 seeds, the generalist (twice: noise-robust and the paper's
# observation scales) and recurrent PPO over 3, two at a time (about 60 minutes on 2 cores); each writes runs/contenders/SyntheticJetRandomized-v0__<name>__seed<s>.
C10=runs/contenders
for job in "residual-ppo 0" "residual-ppo 1" "residual-ppo 2" "residual-ppo 3" "residual-ppo 4" \
           "generalist-ppo 0" "generalist-ppo 1" "generalist-ppo 2" "recurrent-ppo 0" "recurrent-ppo 1" "recurrent-ppo 2" \
           "generalist-paper-scales 0" "generalist-paper-scales 1" "generalist-paper-scales 2"; do
  set -- $job
  d=$C10/SyntheticJetRandomized-v0__$1__seed$2
  [ -f $d/COMPLETE ] && continue
  rm -rf $d
  case $1 in
    generalist-ppo) a="--algo ppo --hyperparams configs/generalist.yml" ;;
    generalist-paper-scales) a="--algo ppo --hyperparams configs/generalist-paper-scales.yml" ;;
    *) a="--algo $1" ;;
  esac
  echo "$a --seed $2 --run-dir $d"
done | xargs -P 2 -L 1 $PY train.py --env-id sj_gym/SyntheticJetRandomized-v0 --compare false --eval-episodes 3
# The benchmark over the frozen suites: classical controllers, the committed reference policies and every contender's seeds.
$PY evaluate.py --suite all --out results/benchmark --controllers \
  "adaptive-inverse,fixed-inverse,baseline-inverse,perfect-inverse (oracle)=perfect-inverse,ppo-paper=ppo:policies/ppo/SyntheticJet-v0_1,ppo-randomized=ppo:policies/ppo/SyntheticJetRandomized-v0_1,generalist-ppo=ppo:$C10/*generalist-ppo__seed*,generalist-paper-scales=ppo:$C10/*generalist-paper-scales__seed*,residual-ppo=ppo:$C10/*residual-ppo__seed*,recurrent-ppo=ppo:$C10/*recurrent-ppo__seed*"
$PY benchmarks/update_readme.py
