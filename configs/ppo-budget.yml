# PPO at the paper controller's actuator budget (train.py --algo ppo --hyperparams configs/ppo-budget.yml --env-id
# sj_gym/SyntheticJetRandomized-v0): configs/generalist.yml's task and settings (unknown jets, faults, gyro noise,
# lagged envs, the robust error reward), trained under two constraints, effort and jet rate each at most `budget`
# times the adaptive inverse's on the same training episodes (paired shadow rows), by a Lagrange multiplier per
# constraint (agents/learning/budget.py; docs/contenders.md). Model selection keeps the lowest validation ISE among the
# evaluations within the budget on the validation episodes.
sj_gym/SyntheticJetRandomized-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 32
  train_noise_free_envs: 16     # of the 24 unlagged envs: clean episodes (most in-distribution suites are)
  action_repeat: 5
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 3.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  train_lagged_envs: 8
  error_scale: 0.03
  termination_penalty: 0.4
  reward_scale: 1.0
  action_center: trim
  action_scale: 0.5
  budget: 1.0
  lagrange_lr: 0.05            # per validation and unit of excess (at 0.2 the jet-rate multiplier passed 2.5 by 380 k steps and
                                # the tracking collapsed: validation ISE 1,058 at 500 k, seed 0; the deployed ratios start far from 1)
  normalize: {norm_obs: false, norm_reward: true}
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
  eval_freq: 25000             # agent steps between validations: each one also a step of the multipliers
