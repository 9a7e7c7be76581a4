# Residual PPO at the paper controller's actuator budget (train.py --algo residual-ppo --hyperparams
# configs/residual-ppo-budget.yml --env-id sj_gym/SyntheticJetRandomized-v0): configs/residual-ppo.yml's randomized
# entry (the correction of u_d before the adaptive inverse, ramped over its 0.2 s hold, decided on the hold's mean
# observation; unknown jets, faults, gyro noise, lagged envs), with its fixed effort and jet-rate penalties replaced by
# two constraints: effort and jet rate each at most `budget` times the adaptive inverse's on the same training
# episodes (paired shadow rows), by a Lagrange multiplier per constraint (agents/learning/budget.py). Model selection
# keeps the lowest validation ISE among the evaluations within the budget on the validation episodes.
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 250000
  policy: MlpPolicy
  n_envs: 64
  train_noise_free_envs: 24     # of the 48 unlagged envs: clean episodes, so the clean conditions are held to the budget too
  action_repeat: 20
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 2.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  train_lagged_envs: 16
  termination_penalty: 10.0
  reward_scale: 1.0
  residual_bound: 1.0
  residual_ramp: true
  residual_obs_mean: true
  budget: 1.0
  lagrange_lr: 100.0            # its ratios sit within a few per cent of 1 from the start: a 2 % excess moves lambda by 2 per
                                # validation (at 5, seed 0 reached lambda 0.5 by 200 k steps with its ratios still 1.01-1.03)
  normalize: {norm_obs: false, norm_reward: true}
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
  n_steps: 16
  batch_size: 256
  n_epochs: 10
  gamma: 0.96
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64, 64]}
  eval_freq: 25000             # agent steps between validations: each one also a step of the multipliers
