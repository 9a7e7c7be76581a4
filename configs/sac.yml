# SAC (train.py --algo sac; stable-baselines3): the off-policy reference learner for fault-tolerant flight control
# (Dally & van Kampen 2022), from scratch. The sj_gym wrappers as configs/ppo.yml (action repeat, short training
# episodes, trim centre, fixed observation scales). The randomized entry (the `sac` row) trains on configs/generalist.yml's
# distribution with its robust error reward, deciding every 10 base steps on 16 native envs with one gradient step per
# 4 agent steps: at configs/ppo.yml's hold of 5 and 4 envs it did not learn in 150 k steps (docs/contenders.md).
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
  action_center: trim
  action_scale: 0.5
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
  policy_kwargs: {log_std_init: -3.0, net_arch: [64, 64]}
  eval_freq: 15000
sj_gym/SyntheticJetDisturbed-v0: *default
sj_gym/SyntheticJetRandomized-v0:  # the `sac` row: SAC from scratch on the generalist distribution (docs/contenders.md)
  <<: *default
  n_timesteps: 240000           # agent steps: about 10 min per seed, two trainings at a time on 2 cores
  n_envs: 16                    # 16 rows of the native batch per vector step...
  gradient_steps: 4             # ...and 4 gradient steps of 256: one per 4 agent steps (SAC's update bounds the wall)
  train_lagged_envs: 4
  action_repeat: 10             # a decision every 0.1 s: gamma 0.98 looks ~5 s ahead, as 0.99 at 0.05 s
  gamma: 0.98
  learning_rate: 1.0e-3
  learning_starts: 5000
  # configs/generalist.yml's distribution, envelope, observation scales and robust error reward (no effort or rate
  # terms): the default's recipe, with SAC in the place of PPO
  train_env_kwargs: {x_max: 3.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  error_scale: 0.03
  termination_penalty: 0.4
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
  eval_freq: 10000
