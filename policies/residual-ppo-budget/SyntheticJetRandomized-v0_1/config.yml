# train.py --hyperparams accepts this file (rl-baselines3-zoo layout)
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 250000
  n_envs: 64
  action_repeat: 20
  train_episode_seconds: 20.0
  termination_penalty: 10.0
  reward_scale: 1.0
  error_scale: 0.0
  normalize:
    norm_obs: false
    norm_reward: true
  eval_freq: 25000
  action_center: null
  train_start_time_max: 80.0
  train_env_kwargs:
    x_max: 2.0
    sensor_noise: 0.03
    randomization:
      fault_probability: 0.5
      fault_window:
      - 0.0
      - 100.0
      paper_jets_probability: 0.25
  obs_scale:
  - 0.1
  - 0.05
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
  - 0.03
  - 0.03
  - 0.05
  action_scale: 1.0
  residual_bound: 1.0
  residual_target: desired_control
  residual_base: adaptive-inverse
  residual_ramp: true
  residual_obs_mean: true
  train_lagged_envs: 16
  train_noise_free_envs: 24
  effort_penalty: 0.0
  smoothness_penalty: 0.0
  budget: 1.0
  lagrange_lr: 100.0
  lagrange_measure: validation
  policy: MlpPolicy
  n_steps: 16
  batch_size: 256
  n_epochs: 10
  gamma: 0.96
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    log_std_init: -2.0
    net_arch:
    - 64
    - 64
