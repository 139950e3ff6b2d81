# The benchmark's protocols: what `ejgym benchmark --quick / --full / --protocol NAME` solves, trains and
# evaluates. Read by experiments/benchmark.py (yaml.safe_load, checked against its schema there), which
# expands each protocol into its training and evaluation jobs; problems, presets and algorithms come from
# the registries (agents.problems.PROBLEMS, agents.algorithms.ALGORITHMS), named here only where a
# protocol picks one by name.
#
# A protocol's keys:
#   curve_points   final times of each problem's optimal curve (Fig. 6 of seed 001); 0: none
#   budget         what every agent trains for, in agent decisions (issue 26): yaml (default): the n_timesteps of
#                  its YAML block, calibrated once on a stated reference run (agents/hyperparams/*.yml,
#                  `ejgym bench budgets`); quick: the quick job's budgets (agents.algorithms). A unit then learns
#                  the same on any machine under any load; its wall-clock and CPU time are measured, not used
#   wall_clock     (old protocols only) seconds of wall-clock per agent instead of a budget in decisions
#   validation_episodes  episodes that choose each agent's selected model among its checkpoints (default 10)
#   test_episodes  episodes its selected and final models are scored on (default 100; agents.episode_sets)
#   presets        the presets whose optimum and reference policies are solved: all (default) or a list of ids
#   curves         the problems whose optimal curve is computed (default: every problem that has one)
#   errata         the problems whose papers' errata are computed (default: every problem with a solved preset)
#   training       rows of agents, in order; each row one of
#                    kind: presets    presets (all | quick: each problem's quick presets | a list of ids)
#                                     x algorithms (a list of names | {with: [flags of agents.algorithms]})
#                                     x seeds; optional timesteps, eval_freq, overrides
#                    kind: guided     each preset's guided method (the problem's settings) x seeds
#                    kind: searched   (wall_clock protocols only) PPO then the output-layer search
#   tracks         the generalisation and robustness tracks of every problem (issue 11); their agents come
#                  after the rows
#     generalisation   episodes: of each family's held-out set (held_out: agents.episode_sets.HELD_OUT_EPISODES);
#                      training (optional): agents trained on each family: algorithms, seeds,
#                      validation_episodes (choosing the selected model), worst (episodes replayed for the figure);
#                      distilled (optional): the distilled agents: seeds, validation_episodes, worst (optional)
#     robustness       episodes: of each quick preset under its problem's default disturbance;
#                      agents: rows (every agent of the training rows on those presets, pure RL and guided) or
#                      {algorithms, seeds}; training (optional): agents trained under it; families (optional,
#                      default false): each randomised family's held-out episodes under the same disturbance, its
#                      robustness references and the generalisation track's agents (pure RL and distilled)

# The README's main job: every preset solved; each problem's quick presets x the quick job's algorithms, on
# the quick budgets in decisions (about a minute each on the reference machine, two at a time), each selected
# on 10 validation episodes and scored on 100 test episodes; a slice of the tracks.
quick:
  curve_points: 100
  budget: quick
  training:
    - kind: presets
      presets: quick
      algorithms: {with: [benchmarked, in_quick]}
      seeds: [0]
  tracks:
    generalisation:
      episodes: 10
    robustness:
      episodes: 10
      agents: rows

# The measured protocol (issue 26): every preset x the benchmarked algorithms x 5 seeds and a guided row per
# preset x 5 seeds, each agent on its budget in decisions, selected on 10 validation episodes, its selected and
# final models scored on 100 test episodes and shipped; the tracks, with every row scored under the disturbance.
full:
  curve_points: 200
  budget: yaml
  training:
    - kind: presets
      presets: all
      algorithms: {with: [benchmarked]}
      seeds: [0, 1, 2, 3, 4]
    - kind: guided
      seeds: [0, 1, 2, 3, 4]
  tracks:
    generalisation:
      episodes: held_out
      training:  # pure RL on each family: every benchmarked algorithm, as on the presets (issue 28)
        algorithms: {with: [benchmarked]}
        seeds: [0, 1, 2, 3, 4]
        validation_episodes: 10
        worst: 3
      distilled:
        seeds: [0, 1, 2, 3, 4]
        validation_episodes: 10
        worst: 3
      hidden:
        algorithms: {with: [benchmarked, on_tracks]}
        seeds: [0, 1, 2, 3, 4]
        validation_episodes: 10
        history: 8
    robustness:
      episodes: 100
      agents: rows
      families: true  # each family under the disturbance too: its references and its observed agents (issue 28)
      training:
        algorithms: {with: [benchmarked, on_tracks]}
        seeds: [0, 1, 2, 3, 4]
        validation_episodes: 10

# For the fault tests: two 64-step PPO units with tiny networks on the cheapest preset, no curve, no errata.
smoke:
  curve_points: 0
  validation_episodes: 1
  test_episodes: 2
  presets: [VSAEnergyPumpingLinearT2-v0]
  curves: []
  errata: []
  training:
    - kind: presets
      presets: [VSAEnergyPumpingLinearT2-v0]
      algorithms: [ppo]
      seeds: [0, 1]
      timesteps: 64
      eval_freq: 32
      overrides: {n_envs: 2, n_steps: 16, batch_size: 16, policy_kwargs: "dict(net_arch=[8])"}
