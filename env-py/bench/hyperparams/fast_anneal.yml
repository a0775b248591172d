# fast_held.yml with the exploration noise falling on a line in log std, from exp(-4) (7 mA)
# to exp(-6) (0.9 mA) at the end (train's `log_std_final`): the policy's mean learns to soften
# its own noise's cost, which the deterministic policy then pays (BENCHMARKS.md, "Exploration
# noise masks the deterministic policy's cost"); a falling noise moves the objective towards
# the deterministic J that is evaluated.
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
  log_std_final: -6.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-4.0, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
