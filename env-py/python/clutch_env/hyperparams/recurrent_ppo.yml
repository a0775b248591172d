# RecurrentPPO (sb3-contrib, an LSTM policy) for `python -m clutch_env train --algo
# recurrent_ppo`: the PPO entries of ppo.yml with an LSTM of 64 units, so that the policy can
# infer the drawn plant from how it answers (issue #33). Fewer, longer rollouts per env: the
# LSTM is trained on whole sequences of n_steps.
residual: &residual
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpLstmPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-1.5)"
  env_options:
    action_mode: residual
    action_repeat: 5
    randomization: nominal
direct:
  <<: *residual
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-1.0)"
  env_options:
    action_mode: direct
    action_repeat: 5
    randomization: nominal
