# fast_ppo.yml with gamma 0.995: on the launch's validation draw (16 plants, seed 4242,
# base 4.961) it scored 4.878 against gamma 1's 4.928 at 2e6 steps, better on 3 of 3 seeds;
# on the downshift the two tie (2.553 against 2.557) and on the upshift gamma 1 is better
# (BENCHMARKS.md, "Training settings"). The study's fast_discounted agent.
# The fast path of the issue-33 study (`python -m clutch_env train --backend sbx`): PPO of
# sbx-rl (JAX) on 256 native envs, residual over tuned slip control at the v0 scale of 0.375 A
# per unit action (the oracle's). A quiet start (exp(-3.5): 11 mA of noise, ppo_quiet.yml) with
# the actor's last layer initialised as SB3 does (ortho_init: gain 0.01, so the mean starts at
# the base; sbx's default initialisation starts it tenths of an action away).
residual:
  n_envs: 256
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: true
  learning_rate: 1.0e-4
  n_steps: 128
  batch_size: 8192
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.5, ortho_init=True)"
  env_options:
    action_mode: residual
    action_repeat: 5
