# CrossQ (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).
#
# Not tuned yet: SAC's settings (sac.yml; reward normalisation, action repeat 4) with CrossQ's own
# learning rate 1e-3 and policy delay 3 (its paper and sb3-contrib defaults). Its batch-normalised critic
# is the point of the method; sb3-contrib's default critic (2048 x 2048) is cut to 256 x 256 to fit
# this project's CPU budget. `python -m rl_zoo3.train --algo crossq --env <id> --gym-packages envs
# --conf-file agents/hyperparams/crossq.yml`.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: {shaping: time, shaping_gamma: 0.9975}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 1000
  gamma: 0.99
  learning_rate: !!float 1e-3
  policy_delay: 3
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"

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
  learning_rate: !!float 1e-3
  policy_delay: 3
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"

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
