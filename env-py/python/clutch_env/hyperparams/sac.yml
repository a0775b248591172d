# SAC hyperparameters for ClutchEngagement-v0 (rl-baselines3-zoo style; see ppo.yml).
residual:
  n_envs: 4
  n_timesteps: 200000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  train_freq: 4
  gradient_steps: 1
  gamma: 0.995
  tau: 0.01
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
direct:
  n_envs: 4
  n_timesteps: 200000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  train_freq: 4
  gradient_steps: 1
  gamma: 0.995
  tau: 0.01
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_options:
    action_mode: direct
    action_repeat: 5
    randomization: nominal
