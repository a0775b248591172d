# The recurrent agent of the issue-33 study (`--algo recurrent_ppo`, sb3-contrib's
# RecurrentPPO, PyTorch): fast_ppo.yml's settings with an LSTM of 64 units between the
# observation and the [64, 64] heads, on 64 envs (the LSTM steps sequentially on one CPU
# thread; more envs only lengthen each rollout's wall time).
residual:
  n_envs: 64
  n_timesteps: 10000000
  policy: MlpLstmPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 2048
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-3.5)"
  env_options:
    action_mode: residual
    action_repeat: 5
