# PPO hyperparameters in rl-baselines3-zoo's format, one block per problem (issue 26, items 3 and 4).
# `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages envs --conf-file agents/hyperparams/ppo.yml`
# trains with these settings too; `ejgym train --algo ppo --env <id>` reads the same file.
# The zoo keys hyperparameters by env id alone, so every preset has its id (ViscoElasticRestToRestA-v0, ...), but
# the presets of a problem share ONE block (a YAML alias): nothing is tuned on a scored preset.
#
# Equal for every benchmarked algorithm (PPO, SAC, TQC; tests/test_equal_tuning.py): the env side, a decision
# every 4 env steps (ActionRepeat 4), normalised observations, rest-to-rest's shaping on a lower estimate of the
# time to go, the VSA's dense reward, each discounted per env step by the agent's gamma ** (1/4), so that the
# shaping telescopes over a decision and leaves the optimal policy unchanged.
#
# Budgets (n_timesteps) are agent decisions (env steps / 4): `ejgym bench budgets` (40 s per algorithm and problem,
# one torch thread, OMP_NUM_THREADS=1), 2026-12-23 17:06-17:12 UTC, this project's machine (Linux x86_64, 2 shared
# cores, Python 3.11.7), load average 0.43 before and 2.76 after (other jobs started during it). Measured: PPO
# decided 3225, 3314, 3118 times per second on rest-to-rest C, energy pumping cubic T4, throwing cubic T4, so
# budgets of 480,000, 500,000, 470,000 decisions. A budget is what the algorithm decides in 150 s there (the
# protocol's reference unit length: every algorithm about the same wall-clock on that one run), to 2 significant
# figures. It is frozen: a unit trains for it on any machine and under any load, and its wall-clock is measured,
# not used to stop it (docs/tuning.md, "Budgets in decisions").
#
# Tuning record: docs/tuning.md. A 256x256 network, 16 envs, batch 1024 and ActionRepeat 4 took PPO from a local
# optimum (VSA 0.69 of the optimum; case A 13 s against an LP bound of 9.1 s) to about 0.99 (VSA) and 0.95 (A).
# The per-preset tweaks of earlier rounds (energy pumping cubic T4: gae_lambda 0.99, EnergyWarmup, the
# total-energy reward; throwing linear T4: gae_lambda 0.99; throwing cubic T4: those and DiscreteActions n=3 with
# ent_coef 0.05) were chosen by looking at the scored episode, and SAC and TQC got none of them: they are no longer
# used (docs/tuning.md, "Equal tuning").

ViscoElasticRestToRest-v0: &rest_to_rest
  n_envs: 16
  n_timesteps: 480000  # 3224.7 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  # shaping discount = gamma ** (1/4) = 0.995 ** 0.25 per env step
  env_kwargs: {shaping: time, shaping_gamma: 0.9987476493904754}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256])"

ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  # equal tuning (issue 26): trial 1 of results/tuning-measured/ppo__VSAEnergyPumpingCubicT4-v0.log, validation 0.550 vs 0.456 for the block before;
  # dense reward discount = gamma ** (1/4) = 1, the env's default reward_gamma
  n_envs: 16
  n_timesteps: 500000  # 3314.1 decisions/s x 150 s
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_steps: 128
  batch_size: 512
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: 0.0006297360623126973
  policy_kwargs: "dict(net_arch=[256, 256])"
  n_epochs: 20
  ent_coef: 0.0003693973129903335

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
VSAEnergyPumpingCubicT4-v0: *vsa

# The throwing task of seed 001 (objective link_velocity): the VSA settings, with the problem's own budget.
VSAThrowingLinearT2-v0: &throwing
  <<: *vsa
  n_timesteps: 470000  # 3117.8 decisions/s x 150 s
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
