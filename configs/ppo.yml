# PPO hyperparameters per env id, in rl-baselines3-zoo's layout (env id -> settings).
# Differences from the zoo: policy_kwargs is a YAML mapping (never eval'd), and the
# sj_gym-specific keys are documented in agents/learning/hyperparams.py (TrainingSpec). Why these values (many envs,
# large minibatches, few epochs, a high rate, the robust error reward): docs/contenders.md and docs/performance.md.
sj_gym/SyntheticJet-v0: &default
  n_timesteps: 500000           # agent steps (SB3's count; each is action_repeat env steps)
  policy: MlpPolicy
  n_envs: 32                    # rows of one native batch, stepped together
  action_repeat: 5              # agent step 0.05 s: gamma 0.99 looks ~5 s ahead (unstable mode: 2.2 s)
  train_episode_seconds: 20.0   # training episodes; evaluation runs the full 100 s scenario
  train_start_time_max: 80.0    # ...starting anywhere in [0, 80] s, so they see Eq. 36's t > 50 s part
  train_env_kwargs: {x_max: 3.0}  # a tighter envelope for training (the env's is 10): bounded divergent episodes
  error_scale: 0.03             # deg/s: train on the Cauchy loss of e (the ISE below 0.03 deg/s, log above), so the
                                # divergent phase does not set the critic's scale (sj_gym.wrappers.RobustErrorReward)
  termination_penalty: 0.4      # subtracted on leaving the envelope: over the robust cost of a whole 20 s training
                                # episode flown at |e_i| = 6 deg/s on every axis (0.21), so leaving early does not pay
  reward_scale: 1.0
  action_center: trim           # commands centred on the prior's zero-deflection input...
  action_scale: 0.5             # ...over half the env's range
  normalize: {norm_obs: false, norm_reward: true}
  # fixed observation scales (x, x_m, r, d, e); running statistics would be dominated by divergence
  obs_scale: [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.001, 0.05]
  n_steps: 64                   # 32 x 64 = 2048 agent steps per rollout...
  batch_size: 512               # ...in 4 minibatches...
  n_epochs: 5                   # ...5 times: 20 gradient steps per rollout, the update's cost (benchmarks/bench_time_to_quality.py)
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_4.0e-3     # decays linearly to 0 over n_timesteps
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -1.0, net_arch: [64, 64]}  # first exploration std e^-1 = 0.37 (policy units, [-1, 1]);
                                # at e^-2 seed 8 stayed divergent for 400 k steps (docs/contenders.md)
  eval_freq: 50000              # agent steps between evaluations (and checkpoints)
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0: *default
