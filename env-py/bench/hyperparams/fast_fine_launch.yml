# fast_ppo_launch.yml on the -v2 vehicle ids' residual action (see fast_fine.yml): the same
# noise in amperes, 2.5 mA = exp(-0.7) units of 5 mA.
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: true
  learning_rate: 1.0e-4
  n_steps: 128
  batch_size: 8192
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-0.7, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
