# SAC of the shipped residual entry (clutch_env/hyperparams/sac.yml) with a quiet target:
# the entropy coefficient is still learned, but towards a target entropy of -3 nats instead of
# SB3's -dim(action) = -1. A Gaussian's entropy is ln(sigma) + 1.42, so the target is a noise of
# sigma = 0.012 of the action range (4.5 mA at the residual scale of 0.375 A; between the
# quiet PPO settings of the gearshifts and the launch) instead of 0.09.
# (SB3's SAC uses `log_std_init` only with gSDE; its noise is set by the entropy target.)
residual:
  n_envs: 4
  n_timesteps: 1000000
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
  target_entropy: -3.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
