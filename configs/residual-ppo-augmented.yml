# Residual PPO on the augmented-error adaptive inverse (issue 46, ask 3): configs/residual-ppo.yml's recipe, every
# value the same, with residual_base: augmented-inverse. The base's laws are driven by e_a = e - x_Delta
# (agents/controllers/augmented.py), so V_a never rises whatever the correction: no premise on the reach, and the
# correction is not limited to it. The price: the adaptation no longer absorbs the correction (the policy owns its
# effect through x_Delta).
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
  residual_base: augmented-inverse
  residual_bound: 1.0           # deg on each u_d_i (u_d's RMS on the paper scenario: 2.2, 0.2, 1.0 deg per axis pair)
  # the adaptive inverse's own effort and rate on the paper scenario (1826 deg^2 s and 941 deg per 100 s) cost
  # 0.09 and 0.19 at these weights, against its ISE of 0.058: the same order, so neither dominates
  effort_penalty: 5.0e-5
  smoothness_penalty: 2.0e-4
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
  # unknown jets (a quarter of the episodes with the paper's Table 2-3 jets), half the episodes with a fault of the
  # suites' kinds, gyro noise, 16 of the 64 envs lagged
  train_env_kwargs: {x_max: 2.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  # one decision per 20 base steps (0.2 s) instead of 5: a quarter of the decisions, so a quarter of the residual's
  # noise-driven jumps, and the same 5 s horizon (gamma 0.96 per decision); 64 native envs x 16 steps (16 of them
  # lagged), a 1,024-sample rollout of 12.8 s per row, as collection costs per call, not per row; it reaches the
  # row's quality in far fewer agent steps (docs/performance.md; benchmarks/bench_time_to_quality.py)
  action_repeat: 20
  gamma: 0.96
  n_timesteps: 250000
  eval_freq: 12500
  n_envs: 64
  n_steps: 16
  train_lagged_envs: 16
  # each decision's correction ramps over its 0.2 s hold from the one in force (a jump every 0.2 s was most of the
  # residual's added jet motion), and the policy decides on the mean of its hold's 20 observations, not the last
  # noisy one; the correction stays in the same box, so the guarantee is unchanged (docs/contenders.md)
  residual_ramp: true
  residual_obs_mean: true
  # observation scales the gyro noise does not saturate (configs/generalist.yml; benchmarks/bench_obs_clipping.py)
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
