# The launch's fast_ppo_launch.yml with exploration noise exp(-3) (19 mA) held over 16 agent steps, learning rate lin_2e-4
# (BENCHMARKS.md, "Held exploration noise on the launch").
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: true
  learning_rate: lin_2.0e-4
  n_steps: 128
  batch_size: 8192
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.0, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
