# The fast path of the issue-33 study (`python -m clutch_env train --backend sbx`): PPO of
# sbx-rl (JAX) on 256 native envs, residual over tuned slip control at the v0 scale of 0.375 A
# per unit action (the oracle's). A quiet start (exp(-3.5): 11 mA of noise, ppo_quiet.yml) with
# the actor's last layer initialised as SB3 does (ortho_init: gain 0.01, so the mean starts at
# the base; sbx's default initialisation starts it tenths of an action away).
# gamma 1: J is undiscounted and episodes are finite (the time is observed); measured on the
# upshift's validation draw (16 plants, seed 4242, base 2.613), one seed, 2e6 steps:
# gamma 1 2.559, gamma 0.995 2.575 (BENCHMARKS.md, "Training settings").
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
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
