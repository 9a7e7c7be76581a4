# train.py --hyperparams accepts this file (rl-baselines3-zoo layout)
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 240000
  n_envs: 16
  action_repeat: 10
  train_episode_seconds: 20.0
  termination_penalty: 0.4
  reward_scale: 1.0
  error_scale: 0.03
  normalize:
    norm_obs: false
    norm_reward: true
  eval_freq: 10000
  action_center: trim
  train_start_time_max: 80.0
  train_env_kwargs:
    x_max: 3.0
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
  action_scale: 0.5
  residual_bound: 0.0
  residual_target: action
  residual_ramp: false
  residual_obs_mean: false
  train_lagged_envs: 4
  effort_penalty: 0.0
  smoothness_penalty: 0.0
  policy: MlpPolicy
  batch_size: 256
  gamma: 0.98
  learning_rate: 0.001
  ent_coef: auto
  policy_kwargs:
    log_std_init: -3.0
    net_arch:
    - 64
    - 64
  buffer_size: 300000
  learning_starts: 5000
  tau: 0.005
  train_freq: 1
  gradient_steps: 4
