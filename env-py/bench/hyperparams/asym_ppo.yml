# The asymmetric actor-critic of the issue-33 study (`python -m clutch_env train --privileged`):
# SB3's PPO (PyTorch; sbx has no asymmetric policy) with fast_ppo.yml's settings, whose critic
# also reads the drawn plant (clutch_env.privileged) while the actor reads the sensors.
# Residual over tuned slip control at the v0 scale of 0.375 A per unit action; a quiet start
# (exp(-3.5): 11 mA of noise) with ortho_init (the mean starts at the base); gamma 1 (J is
# undiscounted, BENCHMARKS.md "Training settings").
residual:
  n_envs: 256
  n_timesteps: 10000000
  normalize: true
  learning_rate: 1.0e-4
  n_steps: 128
  batch_size: 8192
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.5, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
