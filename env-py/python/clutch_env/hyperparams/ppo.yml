# PPO hyperparameters for ClutchEngagement-v0, in the style of rl-baselines3-zoo: one entry
# per action mode; `env_options` are the environment's options (clutch_env.default_options()).
# Tuned on this machine within the 30-minute budget (README, "Results").
residual:
  n_envs: 16
  n_timesteps: 1500000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
direct:
  n_envs: 16
  n_timesteps: 1500000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_options:
    action_mode: direct
    action_repeat: 5
    randomization: nominal
