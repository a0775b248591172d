# fast_ppo.yml with exploration noise held over 16 agent steps (80 ms; sbx's gSDE option,
# use_sde with sde_sample_freq: one draw per env reused until the next), exp(-4) of 0.375 A
# = 7 mA, and a learning rate falling linearly from 2e-4 to 0. The idea: white noise pays
# current variation and clamp-load reversals at every step and largely averages out in the
# actuator's lag; a held draw probes slower corrections, like the oracle's profiles
# (measured on the launch: BENCHMARKS.md, "Held exploration noise on the launch").
# Above 7 mA (exp(-3): 19 mA) the deterministic policy improved and then drifted back as the
# stochastic one learned to live with its own noise.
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
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-4.0, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
