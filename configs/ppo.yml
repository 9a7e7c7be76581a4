# PPO hyperparameters per env id, in rl-baselines3-zoo's layout (env id -> settings).
# Differences from the zoo: policy_kwargs is a YAML mapping (never eval'd), and the
# sj_gym-specific keys are documented in agents/learning/hyperparams.py (TrainingSpec). Tuning history
# (ISE on the paper scenario, fixed inverse 7.14, adaptive inverse 0.058): see README.
sj_gym/SyntheticJet-v0: &default
  n_timesteps: 2000000          # agent steps (SB3's count; each is action_repeat env steps)
  policy: MlpPolicy
  n_envs: 8
  action_repeat: 5              # agent step 0.05 s: gamma 0.99 looks ~5 s ahead (unstable mode: 2.2 s)
  train_episode_seconds: 20.0   # training episodes; evaluation runs the full 100 s scenario
  train_start_time_max: 80.0    # ...starting anywhere in [0, 80] s, so they see Eq. 36's t > 50 s part
  train_env_kwargs: {x_max: 2.0}  # a tighter envelope for training: short, bounded divergent episodes
  termination_penalty: 10.0     # subtracted on leaving the envelope
  reward_scale: 1.0
  action_center: trim           # commands centred on the prior's zero-deflection input...
  action_scale: 0.5             # ...over half the env's range
  normalize: {norm_obs: false, norm_reward: true}
  # fixed observation scales (x, x_m, r, d, e); running statistics would be dominated by divergence
  obs_scale: [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.001, 0.05]
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_5.0e-4     # decays linearly to 0 over n_timesteps
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64, 64]}
  eval_freq: 50000              # agent steps between evaluations (and checkpoints)
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0: *default
