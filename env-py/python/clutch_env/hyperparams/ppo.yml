# PPO hyperparameters in the format of rl-baselines3-zoo: one entry per Gymnasium id (the
# registered tasks, clutch_env.TASKS), read as they are by
#   python -m rl_zoo3.train --algo ppo --env ClutchEngagement-v1 --gym-packages clutch_env \
#       --conf-file clutch_env.hyperparams.ppo
# (or --conf-file <this file>). `policy_kwargs` is a string, as the zoo wants it.
# Tuned on ClutchEngagement(-Direct)-v1 on this machine within the 30-minute budget (README,
# "Results"); the vehicle tasks reuse the residual entry (not tuned for them).
ClutchEngagement-v1: &residual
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
ClutchEngagementDirect-v1: &direct
  <<: *residual
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
ClutchUpshift-v0: *residual
ClutchDownshift-v0: *residual
ClutchLaunch-v0: *residual
ClutchUpshift-v1: &vehicle_v1
  # The v1 vehicle ids: residual over tuned slip control at 0.05 A per unit action. A quiet
  # start: exp(-1.6) = 0.2 of the action, 10 mA of coil current (BENCHMARKS.md, "Exploration
  # noise": about a sixth on a tuned base's cost); J is undiscounted, so gamma is near 1.
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.6)"
ClutchDownshift-v1: *vehicle_v1
ClutchLaunch-v1:
  # 3.5 s episodes accumulate the noise's current variation: 2.5 mA (exp(-3) of 0.05 A).
  <<: *vehicle_v1
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.0)"
ClutchUpshift-v2: &vehicle_v2
  # The v2 vehicle ids: the v1 ids' action over ten times the box at a tenth of the scale
  # (5 mA per unit action). The same noise in amperes as v1's entries: 10 mA, exp(0.7) = 2
  # units (2.5 mA on the launch, exp(-0.7)).
  <<: *vehicle_v1
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=0.7)"
ClutchDownshift-v2: *vehicle_v2
ClutchLaunch-v2:
  <<: *vehicle_v1
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-0.7)"

# The entries of `python -m clutch_env train --mode {residual,direct}`: the same
# hyperparameters on the native batch, with the options of the ids above (clutch_env.TASKS;
# tests/python/test_zoo.py checks that they agree).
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
