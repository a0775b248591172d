# The fast path of the issue-33 study (`python -m clutch_env train --backend sbx`): PPO of
# sbx-rl (JAX) on 256 native envs, residual over tuned slip control at the v0 scale of 0.375 A
# per unit action (the oracle's). Quiet start as ppo_quiet.yml (exp(-3.5): 11 mA of noise);
# gamma 1: J is undiscounted and an episode is finite (the time is observed), and every
# discount below 1 ranks late costs (the lurch, the shuffle) below J's weighting of them
# (0.995 at 5 ms steps weights a cost 1 s later at 0.37; measured from outside: gamma 0.995
# +0.23 against the base, gamma 1 +0.05, 5e6 steps, issue 33).
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.5, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
