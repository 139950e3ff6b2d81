# CrossQ (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).
#
# Tuned (issue 13, docs/tuning.md): `ejgym tune --algo crossq --env ViscoElasticRestToRestC-v0` and
# `--env VSAEnergyPumpingCubicT4-v0`, 12 trials of 3 min each, 2026-12-15; each problem's block holds
# the winner on its weakest preset. Rest-to-rest C: only one of 12 trials ever arrived (trial 9,
# validation score 0.271: lr 7.4e-4, gamma 0.98, policy delay 1, critic 512x512); cubic VSA at 4 s:
# 0.327 (trial 3: lr 2.8e-3, gamma 0.995, policy delay 1, learning starts 5000). Both below TQC's
# winner (0.520, 0.426), so TQC is the third algorithm of the full protocol and CrossQ is not benchmarked.
# The env side as for the benchmarked algorithms (ppo.yml), each discount its gamma ** (1/4). Not benchmarked,
# so its budgets were not calibrated (issue 26): n_timesteps is the tuning's 4e4 decisions.
# `python -m rl_zoo3.train --algo crossq --env <id> --gym-packages envs --conf-file agents/hyperparams/crossq.yml`.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  # shaping discount = gamma ** (1/4) = 0.98 ** 0.25 per env step
  env_kwargs: {shaping: time, shaping_gamma: 0.9949620563926881}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 1000
  gamma: 0.98
  learning_rate: !!float 7.38e-4
  policy_delay: 1
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[512, 512]))"
  n_envs: 1
  train_freq: 1
  gradient_steps: 1

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  # dense reward discount = gamma ** (1/4) = 0.995 ** 0.25 per env step
  env_kwargs: {reward_gamma: 0.9987476493904754}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  learning_starts: 5000
  gamma: 0.995
  learning_rate: !!float 2.77e-3
  policy_delay: 1
  batch_size: 256
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"
  n_envs: 1
  train_freq: 1
  gradient_steps: 1

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa

# The throwing task of seed 001 (objective link_velocity): the VSA settings, with the problem's own budget.
VSAThrowingLinearT2-v0: &throwing
  <<: *vsa
  n_timesteps: !!float 4e4
VSAThrowingLinearT4-v0: *throwing
VSAThrowingCubicT2-v0: *throwing
VSAThrowingCubicT4-v0: *throwing

# The randomised family of issue 11 (k in [0.5, 2] N/m, d, m, b, r_f drawn per episode): the
# rest-to-rest settings, not tuned on their own.
# Over the family the observation also holds the goal errors at 3 and at 30 goal boxes (envs.wrappers.GoalZoom,
# issue 28): the same for every algorithm and for the distilled feedback, whose clone could not settle into the box
# without them (docs/tuning.md, "Distilling over the rest-to-rest family: the observation near the goal").
ViscoElasticRestToRestRandom-v0:
  <<: *rest_to_rest
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
    - envs.wrappers.GoalZoom: {factor: 3.0}
    - envs.wrappers.GoalZoom: {factor: 30.0}
# VSAEnergyPumpingLinearRandom-v0, VSAEnergyPumpingCubicRandom-v0 (randomised families, issue 11): the VSA settings, not tuned on their own.
VSAEnergyPumpingLinearRandom-v0: *vsa
VSAEnergyPumpingCubicRandom-v0: *vsa
