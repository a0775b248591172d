# SAC hyperparameters in the format of rl-baselines3-zoo (see ppo.yml):
#   python -m rl_zoo3.train --algo sac --env ClutchEngagement-v1 --gym-packages clutch_env \
#       --conf-file clutch_env.hyperparams.sac
ClutchEngagement-v1: &residual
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
ClutchEngagementDirect-v1: &direct
  <<: *residual
  policy_kwargs: "dict(net_arch=[64, 64])"
ClutchUpshift-v0: *residual
ClutchDownshift-v0: *residual
ClutchLaunch-v0: *residual
ClutchUpshift-v1: &vehicle_v1
  # The v1 vehicle ids (residual over tuned slip control at 0.05 A per unit action): an
  # entropy target of a Gaussian's ln(sigma) + 1.42 = -0.2 nats, sigma = 0.2 of the action
  # (10 mA), as quiet as ppo.yml's v1 entries.
  <<: *residual
  gamma: 0.999
  target_entropy: -0.2
ClutchDownshift-v1: *vehicle_v1
ClutchLaunch-v1: *vehicle_v1
# The v2 vehicle ids (5 mA per unit action over ±10 units): SAC squashes its actions into
# the box, so the same entropy target is the same noise relative to the box, 10 mA as on v1.
ClutchUpshift-v2: *vehicle_v1
ClutchDownshift-v2: *vehicle_v1
ClutchLaunch-v2: *vehicle_v1

# The entries of `python -m clutch_env train --mode {residual,direct}` (see ppo.yml).
residual:
  <<: *residual
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
direct:
  <<: *direct
  env_options:
    action_mode: direct
    action_repeat: 5
    randomization: nominal
