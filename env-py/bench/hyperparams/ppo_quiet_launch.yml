# bench/hyperparams/ppo_quiet.yml for the launch: an initial noise of exp(-5) = 0.007 of the
# action range (2.5 mA). The launch's episodes are 3.5 s long, so the quiet gearshift setting's
# noise (exp(-3.5)) alone doubles the base's cost there (exploration_cost.py: tuned slip control
# 5.5, with that noise 11.4); this one adds a seventh (6.3), as -3.5 does on the upshift.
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
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-5.0)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
