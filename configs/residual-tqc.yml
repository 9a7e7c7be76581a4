# Residual TQC on the desired deflection (train.py --algo residual-tqc): configs/tqc.yml's learner in the
# place of PPO in configs/residual-ppo.yml: the adaptive inverse flies and the policy moves each u_d_i by at most
# residual_bound deg before the inverse (the variant the paper's analysis covers), with the effort and rate terms.
sj_gym/SyntheticJet-v0: &default
  n_timesteps: 150000           # agent steps (4 envs: 37500 vector steps, a gradient step each)
  policy: MlpPolicy
  n_envs: 4
  action_repeat: 5
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 2.0}
  termination_penalty: 10.0
  reward_scale: 1.0
  residual_bound: 1.0
  effort_penalty: 5.0e-5
  smoothness_penalty: 2.0e-4
  normalize: {norm_obs: false, norm_reward: true}
  obs_scale: [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.001, 0.05]
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {log_std_init: -3.0, net_arch: [64, 64], n_critics: 2, n_quantiles: 25}
  eval_freq: 15000
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0:
  <<: *default
  train_env_kwargs: {x_max: 2.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  train_lagged_envs: 1
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
