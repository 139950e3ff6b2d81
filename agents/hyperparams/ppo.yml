# PPO hyperparameters in rl-baselines3-zoo's format, one block per env id.
# `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages envs --conf-file agents/hyperparams/ppo.yml`
# trains with these settings too; `ejgym train --algo ppo --env <id>` reads the same file.
# Presets have their own ids (ViscoElasticRestToRestA-v0, VSAEnergyPumpingLinearT2-v0, ...) because the
# zoo keys hyperparameters by env id alone; YAML anchors share the common settings.
# Tuning record: docs/tuning.md (work in progress).

ViscoElasticRestToRest-v0: &rest_to_rest
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs: {shaping: time, shaping_gamma: 0.99}
  n_steps: 256
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64])"

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 256
  batch_size: 256
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[64, 64])"

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa
