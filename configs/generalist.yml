# Generalist PPO (train.py --algo ppo --hyperparams configs/generalist.yml --env-id sj_gym/SyntheticJetRandomized-v0):
# configs/ppo.yml's settings (32 native envs x 64 steps, 5 epochs of 512, lin 4e-3 over 500 k, the robust error reward,
# training envelope x_max 3) on a training distribution of the benchmark's kinds of episodes: unknown jets (the
# randomized scenario; a quarter of the episodes with the paper's Table 2-3 jets), half the episodes with one fault
# (damage, dead or stuck array) at a uniform time, gyro noise on every episode, and 8 of the 32 training envs with
# actuator lag. Training seeds (< 1e8) never meet the suites'.
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 32
  action_repeat: 5
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 3.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  train_lagged_envs: 8
  error_scale: 0.03             # configs/ppo.yml's: the Cauchy loss of the true error e (not the measured one)
  termination_penalty: 0.4
  reward_scale: 1.0
  action_center: trim
  action_scale: 0.5
  normalize: {norm_obs: false, norm_reward: true}
  # observation scales for noisy gyros: the measured x and e carry sigma = 0.03 deg/s, so their scales are at least
  # about sigma (configs/ppo.yml's 0.002 and 0.001 for pitch put the noise at the +-10 clip; the noise-free x_m keeps 0.002)
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
  n_steps: 64
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_4.0e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64, 64]}
  eval_freq: 50000
