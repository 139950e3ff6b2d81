# SAC hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs: {shaping: time, shaping_gamma: 0.99}
  learning_starts: 1000
  gamma: 0.99
  learning_rate: !!float 1e-3
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=[64, 64])"

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs: {reward_gamma: 0.99}
  learning_starts: 1000
  gamma: 0.99
  learning_rate: !!float 1e-3
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=[64, 64])"

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa
