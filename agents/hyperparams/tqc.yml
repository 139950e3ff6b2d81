# TQC (sb3-contrib) hyperparameters in rl-baselines3-zoo's format, one block per env id (see ppo.yml).
#
# Tuned (issue 13, docs/tuning.md): `ejgym tune --algo tqc --env ViscoElasticRestToRestC-v0` and
# `--env VSAEnergyPumpingCubicT4-v0`, 12 trials of 3 min each, 2026-12-15. The same trial won both
# studies (rest-to-rest C: best validation score 0.520; cubic VSA at T = 4 s: 0.426): one gradient
# step per 4 decisions (train_freq 4, gradient_steps 1; the default one per decision saw a third of
# the decisions in the same wall-clock), lr 2.9e-3, gamma 0.98, tau 0.01, 256x256, the top 5 of 25
# quantiles dropped per critic. It is written into both problems' blocks (each problem's weakest
# preset stands for its presets). The env's discounting of the shaping and of the dense reward was then
# 0.9975 per env step, which matches gamma 0.99, not 0.98: it is now 0.98 ** (1/4), as for every algorithm
# (issue 26; the env side is the same for PPO, SAC and TQC, see ppo.yml).
#
# Budgets (n_timesteps) are agent decisions (env steps / 4) at a fixed update ratio of 1/4 gradient step per
# decision (gradient_steps / (train_freq * n_envs)): `ejgym bench budgets` (40 s per algorithm and problem, one
# torch thread, OMP_NUM_THREADS=1), 2026-12-23 17:06-17:12 UTC, this project's machine (Linux x86_64, 2 shared
# cores, Python 3.11.7), load average 0.43 before and 2.76 after (other jobs started during it). Measured: TQC
# decided 134, 114, 92 times per second on rest-to-rest C, energy pumping cubic T4, throwing cubic T4, so budgets
# of 20,000, 17,000, 14,000 decisions. A budget is what the algorithm decides in 150 s there (the protocol's
# reference unit length: every algorithm about the same wall-clock on that one run), to 2 significant figures. It
# is frozen: a unit trains for it on any machine and under any load, and its wall-clock is measured, not used to
# stop it (docs/tuning.md, "Budgets in decisions"). `python -m rl_zoo3.train --algo tqc --env <id> --gym-packages
# envs --conf-file agents/hyperparams/tqc.yml`.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_timesteps: 20000  # 133.7 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  # shaping discount = gamma ** (1/4) = 0.98 ** 0.25 per env step
  env_kwargs: {shaping: time, shaping_gamma: 0.9949620563926881}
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
  n_timesteps: 17000  # 114.1 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  # dense reward discount = gamma ** (1/4) = 0.98 ** 0.25 per env step
  env_kwargs: {reward_gamma: 0.9949620563926881}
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

# The throwing task of seed 001 (objective link_velocity): the VSA settings, with the problem's own budget.
VSAThrowingLinearT2-v0: &throwing
  <<: *vsa
  n_timesteps: 14000  # 91.9 decisions/s x 150 s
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
