# Residual PPO on the action (the ablation: train.py --algo residual-ppo --hyperparams configs/residual-ppo-action.yml):
# the adaptive inverse flies, adaptive laws included, and the policy adds a correction of at most residual_action_bound to
# each array's normalized command (agents/controllers/residual.py). The paper's analysis does not cover it: its laws read the
# uncorrected regressor (docs/contenders.md). configs/residual-ppo.yml is the variant the analysis covers.
# Same settings as configs/ppo.yml unless noted; no AffineAction (the base command is the centre). The randomized
# entry trains on the generalist distribution of configs/generalist.yml.
sj_gym/SyntheticJet-v0: &default
  n_timesteps: 1000000          # agent steps: it starts from the paper controller's performance
  policy: MlpPolicy
  n_envs: 8
  action_repeat: 5
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 2.0}
  termination_penalty: 10.0
  reward_scale: 1.0
  residual_action_bound: 0.2    # a fifth of the half-range of the logarithmic voltage map
  normalize: {norm_obs: false, norm_reward: true}
  obs_scale: [0.1, 0.002, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.01, 0.001, 0.05]
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64, 64]}
  eval_freq: 50000
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0:
  <<: *default
  # unknown jets, half the episodes with a fault of the suites' kinds, gyro noise, 16 of the 64 envs lagged (below)
  train_env_kwargs: {x_max: 2.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0]}}
  # one decision per 20 base steps on 64 native envs x 16 steps (16 lagged), as configs/residual-ppo.yml's entry and
  # for its reasons: collection costs per call, not per row, and a decision held 0.2 s learns in fewer agent steps
  action_repeat: 20
  gamma: 0.96
  n_timesteps: 250000
  eval_freq: 12500
  n_envs: 64
  n_steps: 16
  train_lagged_envs: 16
