# PPO hyperparameters per env id, in rl-baselines3-zoo's layout (env id -> settings).
# Differences from the zoo: policy_kwargs is a YAML mapping (never eval'd), and the
# sj_gym-specific keys below are documented in agents/ppo.py (TrainingSpec).
sj_gym/SyntheticJet-v0: &default
  n_timesteps: 2000000          # agent steps (SB3 count; each is action_repeat base steps)
  policy: MlpPolicy
  n_envs: 8
  action_repeat: 5              # agent step 0.05 s
  train_episode_seconds: 20.0   # training episodes (eval: the full 100 s scenario)
  termination_penalty: 10.0     # subtracted on leaving the safe envelope
  reward_scale: 1.0
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64, 64]}
  eval_freq: 50000              # agent steps between evaluations (and checkpoints)
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0: *default
