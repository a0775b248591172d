# PPO of the shipped residual entry (clutch_env/hyperparams/ppo.yml) with a quiet start: the
# initial standard deviation of the Gaussian action noise is exp(-3.5) = 0.03 of the action
# range (11 mA of coil current at the residual scale of 0.375 A) instead of exp(-1.5) = 0.22.
# Measured by env-py/bench/exploration_cost.py (BENCHMARKS.md): around tuned slip control on
# the upshift the shipped noise alone triples the base's cost (J 10.6 against 3.3), the quiet one
# adds a sixth (3.9). Used by the study's `--hyperparams` runs (README, "Results").
residual:
  n_envs: 16
  n_timesteps: 600000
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
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.5)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
