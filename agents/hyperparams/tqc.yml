# TQC (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).
#
# Tuned (issue 13, docs/tuning.md): `ejgym tune --algo tqc --env ViscoElasticRestToRestC-v0` and
# `--env VSAEnergyPumpingCubicT4-v0`, 12 trials of 3 min each, 2026-12-15. The same trial won both
# studies (rest-to-rest C: best validation score 0.520; cubic VSA at T = 4 s: 0.426): one gradient
# step per 4 decisions (train_freq 4, gradient_steps 1; the default one per decision saw a third of
# the decisions in the same wall-clock), lr 2.9e-3, gamma 0.98, tau 0.01, 256x256, the top 5 of 25
# quantiles dropped per critic. It is written into both problems' blocks (each problem's weakest
# preset stands for its presets). The env's discounting of the shaping and of the dense reward
# (0.9975 per env step) was left as tuned, although it matches gamma 0.99, not 0.98.
# `python -m rl_zoo3.train --algo tqc --env <id> --gym-packages envs --conf-file agents/hyperparams/tqc.yml`.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: {shaping: time, shaping_gamma: 0.9975}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 1000
  gamma: 0.98
  learning_rate: !!float 2.88e-3
  batch_size: 256
  buffer_size: 300000
  top_quantiles_to_drop_per_net: 5
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, n_quantiles=25)"
  n_envs: 1
  train_freq: 4
  gradient_steps: 1
  tau: 0.01

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  # dense reward discounted like the agent: 0.99 per decision = 0.9975 per env step
  env_kwargs: {reward_gamma: 0.9975}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 1000
  gamma: 0.98
  learning_rate: !!float 2.88e-3
  batch_size: 256
  buffer_size: 300000
  top_quantiles_to_drop_per_net: 5
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, n_quantiles=25)"
  n_envs: 1
  train_freq: 4
  gradient_steps: 1
  tau: 0.01

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa

# The throwing task of seed 001 (objective link_velocity): the VSA settings, not tuned on their own.
VSAThrowingLinearT2-v0: *vsa
VSAThrowingLinearT4-v0: *vsa
VSAThrowingCubicT2-v0: *vsa
VSAThrowingCubicT4-v0: *vsa

# The randomised family of issue 11 (k in [0.5, 2] N/m, d, m, b, r_f drawn per episode): the
# rest-to-rest settings, not tuned on their own.
ViscoElasticRestToRestRandom-v0: *rest_to_rest
# VSAEnergyPumpingLinearRandom-v0, VSAEnergyPumpingCubicRandom-v0 (randomised families, issue 11): the VSA settings, not tuned on their own.
VSAEnergyPumpingLinearRandom-v0: *vsa
VSAEnergyPumpingCubicRandom-v0: *vsa
