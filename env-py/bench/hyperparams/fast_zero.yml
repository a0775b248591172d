# fast_ppo.yml with the policy's mean starting exactly at the base (train.start_at_base: the
# output layer of the mean zeroed; ortho_init's gain-0.01 layer starts it a correction away
# while the normaliser has not yet seen the observations).
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: true
  start_at_base: true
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
