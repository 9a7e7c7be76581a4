# train.py --hyperparams accepts this file (rl-baselines3-zoo layout)
sj_gym/SyntheticJet-v0:
  n_timesteps: 500000
  n_envs: 32
  action_repeat: 5
  train_episode_seconds: 20.0
  termination_penalty: 0.4
  reward_scale: 1.0
  error_scale: 0.03
  normalize:
    norm_obs: false
    norm_reward: true
  eval_freq: 50000
  action_center: trim
  train_start_time_max: 80.0
  train_env_kwargs:
    x_max: 3.0
  obs_scale:
  - 0.1
  - 0.002
  - 0.5
  - 0.1
  - 0.002
  - 0.5
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 0.01
  - 0.001
  - 0.05
  action_scale: 0.5
  residual_bound: 0.0
  residual_target: action
  residual_base: adaptive-inverse
  residual_ramp: false
  residual_obs_mean: false
  train_lagged_envs: 0
  train_noise_free_envs: 0
  effort_penalty: 0.0
  smoothness_penalty: 0.0
  budget: 0.0
  lagrange_lr: 0.2
  lagrange_measure: validation
  policy: MlpPolicy
  n_steps: 64
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_4.0e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    log_std_init: -1.0
    net_arch:
    - 64
    - 64
