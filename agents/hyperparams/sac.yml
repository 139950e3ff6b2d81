# SAC hyperparameters in rl-baselines3-zoo's format, one block per problem (see ppo.yml: the presets of a
# problem share one block, and the env side is the same for every benchmarked algorithm).
#
# Budgets (n_timesteps) are agent decisions (env steps / 4) at a fixed update ratio of one gradient step per
# decision (gradient_steps / (train_freq * n_envs) = 1): `ejgym bench budgets` (40 s per algorithm and problem, one
# torch thread, OMP_NUM_THREADS=1), 2026-12-23 17:06-17:12 UTC, this project's machine (Linux x86_64, 2 shared
# cores, Python 3.11.7), load average 0.43 before and 2.76 after (other jobs started during it). Measured: SAC
# decided 122, 95, 109 times per second on rest-to-rest C, energy pumping cubic T4, throwing cubic T4, so budgets
# of 18,000, 14,000, 16,000 decisions. A budget is what the algorithm decides in 150 s there (the protocol's
# reference unit length: every algorithm about the same wall-clock on that one run), to 2 significant figures. It
# is frozen: a unit trains for it on any machine and under any load, and its wall-clock is measured, not used to
# stop it (docs/tuning.md, "Budgets in decisions").
#
# Tuning record: docs/tuning.md. SAC needs its rewards scaled (VecNormalize norm_reward: its entropy bonus
# otherwise swamps rewards of -0.05 per step). The blocks below are the equal tuning's winners (issue 26): 256x256
# networks, slower per decision than the 64x64 of the calibration, so a SAC unit now trains longer than 150 s for
# the same budget in decisions (its wall-clock is measured and reported).

ViscoElasticRestToRest-v0: &rest_to_rest
  # equal tuning (issue 26): trial 0 of results/tuning-measured/sac__ViscoElasticRestToRestC-v0.log, validation 0.452 vs 0.387 for the block before;
  # shaping discount = gamma ** (1/4) = 0.99 ** 0.25 per env step
  n_timesteps: 18000  # 122.4 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: {shaping: time, shaping_gamma: 0.9974905699336811}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_envs: 1
  train_freq: 1
  gradient_steps: 1
  learning_starts: 5000
  gamma: 0.99
  learning_rate: 0.0006466422717414558
  batch_size: 128
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=[256, 256])"
  tau: 0.01

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  # equal tuning (issue 26): trial 4 of results/tuning-measured/sac__VSAEnergyPumpingCubicT4-v0.log, validation 0.397 vs 0.336 for the block before;
  # dense reward discount = gamma ** (1/4) = 0.99 ** 0.25 per env step
  n_timesteps: 14000  # 95.1 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: {reward_gamma: 0.9974905699336811}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_envs: 1
  train_freq: 1
  gradient_steps: 1
  learning_starts: 1000
  gamma: 0.99
  learning_rate: 0.0005899745093938507
  batch_size: 512
  buffer_size: 300000
  policy_kwargs: "dict(net_arch=[256, 256])"
  tau: 0.01

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa

# The throwing task of seed 001 (objective link_velocity): the VSA settings, with the problem's own budget.
VSAThrowingLinearT2-v0: &throwing
  <<: *vsa
  n_timesteps: 16000  # 108.6 decisions/s x 150 s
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
