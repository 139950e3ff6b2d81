# PPO hyperparameters in rl-baselines3-zoo's format, one block per env id.
# `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages envs --conf-file agents/hyperparams/ppo.yml`
# trains with these settings too; `ejgym train --algo ppo --env <id>` reads the same file.
# Presets have their own ids (ViscoElasticRestToRestA-v0, VSAEnergyPumpingLinearT2-v0, ...) because the
# zoo keys hyperparameters by env id alone; YAML anchors share the common settings.
#
# Tuning record (what was tried, with numbers): docs/tuning.md. In short: a 256x256 network, 16 envs,
# batch 1024 and a decision every 4 env steps (ActionRepeat, free in the bound) took PPO from a
# local optimum (VSA 0.69 of the optimum; rest-to-rest case A 13 s against an LP bound of 9.1 s)
# to about 0.99 (VSA) and 0.95 (case A). Budgets are in decisions (env steps / 4), sized to about
# 8-10 minutes per agent on this project's 2-core machine with two agents training at once.

ViscoElasticRestToRest-v0: &rest_to_rest
  n_envs: 16
  n_timesteps: !!float 1.5e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  # potential-based shaping on a lower estimate of the time to go (optimal policy unchanged);
  # its discount is 0.995 per decision = 0.99875 per env step
  env_kwargs: {shaping: time, shaping_gamma: 0.99875}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256])"

# Three forces (DiscreteActions n=3: -1, 0, +1) instead of the continuous force: B seed 0 0.975 in a probe (the
# optimum's final pulse, where the continuous force brakes early and settles with small forces), but the protocol's
# units B seeds 0 and 1 0.902 and 0.902, A and C seed 0 0.812 and 0.780 (coasting at 0 at the end), against 0.912,
# 0.892 and 0.910 with the continuous force on the same machine; so every case keeps the continuous force
# (docs/tuning.md, "Three forces").
ViscoElasticRestToRestA-v0: *rest_to_rest
ViscoElasticRestToRestB-v0: *rest_to_rest
ViscoElasticRestToRestC-v0: *rest_to_rest

VSAEnergyPumping-v0: &vsa
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  n_steps: 256
  batch_size: 1024
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  policy_kwargs: "dict(net_arch=[256, 256])"

VSAEnergyPumpingLinearT2-v0: *vsa
VSAEnergyPumpingLinearT4-v0: *vsa
VSAEnergyPumpingCubicT2-v0: *vsa
# Cubic springs at T = 4 s: both algorithms stop after one pump (1.2 rad of the optimum's 2.37) with
# gae_lambda 0.95; 0.99 (or 1.0) lifts PPO to a second plateau, 1.47 rad (score 0.618, seeds 0 and
# 1 alike, against 0.46-0.51); docs/tuning.md V9-V12. The third pump came with the final energy first
# (EnergyWarmup: for the first half of the run the last step pays the energy reach, not the
# deflection) and the reward shaped on the total energy: 0.990 (seed 0, 5 min, 584 k decisions;
# docs/tuning.md, "The final energy first").
VSAEnergyPumpingCubicT4-v0:
  <<: *vsa
  gae_lambda: 0.99
  env_kwargs: {reward_measure: total_energy}
  env_wrapper:
    - envs.wrappers.EnergyWarmup: {until: 0.5}
    - envs.wrappers.ActionRepeat: {repeat: 4}

# The throwing task of seed 001 (objective link_velocity): the VSA settings, not tuned on their own, except:
VSAThrowingLinearT2-v0: *vsa
# Linear springs at T = 4 s: gae_lambda 0.99 (as energy pumping cubic T4) took PPO from 0.964 (0.95, seed 0) to
# 0.990 / 0.992 / 0.993 (seeds 0-2), 5 min each, 0.69-0.91 M decisions (2026-12-22, docs/tuning.md); on throwing
# cubic T4 it changed nothing (0.169, seed 0).
VSAThrowingLinearT4-v0:
  <<: *vsa
  gae_lambda: 0.99
VSAThrowingCubicT2-v0: *vsa
# Cubic springs at T = 4 s: one pump (0.167) with the VSA settings, and with gae_lambda 0.99 alone (0.169); the
# final energy first and the total-energy reward (as energy pumping cubic T4) found all four pumps, 0.919 with
# gae_lambda 0.95 and 0.947 with 0.99 (seed 0, 5 min, 0.58-0.70 M decisions; docs/tuning.md, "The final energy
# first"). Deciding every 0.02 s (ActionRepeat 2) was worse, 0.902. With the continuous force the protocol's
# seeds scored 0.965 / 0.868 / 0.955: each lost the last switch to stiff by a decision because PPO's Gaussian
# mean there sat at -2.7 (std 0.37), where no sample reaches the other bound. Three forces (-1, 0, +1, a
# categorical policy) with an entropy bonus of 0.05 keep that choice explored: 0.9863 / 0.9875 / 0.9866 in the
# protocol (docs/tuning.md, "Throwing cubic T = 4 s: a choice the Gaussian cannot explore").
VSAThrowingCubicT4-v0:
  <<: *vsa
  gae_lambda: 0.99
  ent_coef: 0.05
  env_kwargs: {reward_measure: total_energy}
  env_wrapper:
    - envs.wrappers.EnergyWarmup: {until: 0.5}
    - envs.wrappers.DiscreteActions: {n: 3}
    - envs.wrappers.ActionRepeat: {repeat: 4}

# The randomised family of issue 11 (k in [0.5, 2] N/m, d, m, b, r_f drawn per episode): the
# rest-to-rest settings, not tuned on their own.
ViscoElasticRestToRestRandom-v0: *rest_to_rest
# VSAEnergyPumpingLinearRandom-v0, VSAEnergyPumpingCubicRandom-v0 (randomised families, issue 11): the VSA settings, not tuned on their own.
VSAEnergyPumpingLinearRandom-v0: *vsa
VSAEnergyPumpingCubicRandom-v0: *vsa
