# Recurrent PPO (train.py --algo recurrent-ppo; sb3-contrib RecurrentPPO, MlpLstmPolicy): memory lets the policy
# identify the jets in context. The randomized entry trains on configs/generalist.yml's distribution (paper jets in the
# mix, noise-proof observation scales).
sj_gym/SyntheticJetRandomized-v0: &default
  n_timesteps: 1000000         # agent steps (the committed seeds' wall and rate: the training table, docs/benchmark.md)
  policy: MlpLstmPolicy
  n_envs: 8
  action_repeat: 5
  train_episode_seconds: 20.0
  train_start_time_max: 80.0
  train_env_kwargs: {x_max: 2.0, sensor_noise: 0.03, randomization: {fault_probability: 0.5, fault_window: [0.0, 100.0], paper_jets_probability: 0.25}}
  train_lagged_envs: 2
  termination_penalty: 10.0
  reward_scale: 1.0
  action_center: trim
  action_scale: 0.5
  normalize: {norm_obs: false, norm_reward: true}
  obs_scale: [0.1, 0.05, 0.5, 0.1, 0.002, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.03, 0.03, 0.05]
  n_steps: 128
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_5.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {log_std_init: -2.0, net_arch: [64], lstm_hidden_size: 64, enable_critic_lstm: false}  # an MLP critic: the update's cost is the actor's LSTM
  eval_freq: 50000
sj_gym/SyntheticJet-v0: *default
sj_gym/SyntheticJetDisturbed-v0: *default
