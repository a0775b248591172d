# fast_ppo.yml on the -v2 vehicle ids' residual action (study.py's ENV_OPTIONS of `fast_fine`:
# 5 mA per unit action over ±10, i.e. ±50 mA around tuned slip control, where fast_ppo.yml
# acts at 0.375 A per unit over ±1). The same noise in amperes: exp(0.7) = 2 units, 10 mA
# (fast_ppo.yml: exp(-3.5) of 0.375 A, 11 mA). Everything else is fast_ppo.yml's.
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
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=0.7, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
