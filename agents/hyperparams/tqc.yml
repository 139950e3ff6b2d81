# TQC (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).
#
# Not tuned yet: SAC's settings (sac.yml; reward normalisation, lr 3e-4, action repeat 4), with the
# zoo's TQC defaults for the distributional critics (25 quantiles per net, the top 2 dropped).
# `python -m rl_zoo3.train --algo tqc --env <id> --gym-packages envs --conf-file agents/hyperparams/tqc.yml`.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: {shaping: time, shaping_gamma: 0.9975}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 1000
  gamma: 0.99
  learning_rate: !!float 3e-4
  batch_size: 256
  buffer_size: 300000
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25)"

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
  gamma: 0.99
  learning_rate: !!float 3e-4
  batch_size: 256
  buffer_size: 300000
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_critics=2, n_quantiles=25)"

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
