# The benchmark's protocols: what `ejgym benchmark --quick / --full / --protocol NAME` solves, trains and
# evaluates. Read by experiments/benchmark.py (yaml.safe_load, checked against its schema there), which
# expands each protocol into its training and evaluation jobs; problems, presets and algorithms come from
# the registries (agents.problems.PROBLEMS, agents.algorithms.ALGORITHMS), named here only where a
# protocol picks one by name.
#
# A protocol's keys:
#   curve_points   final times of each problem's optimal curve (Fig. 6 of seed 001); 0: none
#   wall_clock     seconds of wall-clock per agent, the same for every algorithm and guided method (issue 13),
#                  with a step cap far beyond it; null: the step budget of each agent's YAML block
#   presets        the presets whose optimum and reference policies are solved: all (default) or a list of ids
#   curves         the problems whose optimal curve is computed (default: every problem that has one)
#   errata         the problems whose papers' errata are computed (default: every problem with a solved preset)
#   training       rows of agents, in order; each row one of
#                    kind: presets    presets (all | quick: each problem's quick presets | a list of ids)
#                                     x algorithms (a list of names | {with: [flags of agents.algorithms]})
#                                     x seeds; optional timesteps, eval_freq, overrides (a step-budgeted row)
#                    kind: searched   PPO then the output-layer search on each problem's searched presets x seeds
#                    kind: guided     each preset's guided method (the problem's settings) x seeds
#   tracks         the generalisation and robustness tracks of every problem (issue 11); their agents come
#                  after the rows
#     generalisation   episodes: of each family's held-out set (held_out: agents.episode_sets.HELD_OUT_EPISODES);
#                      training (optional): agents trained on each family: algorithms, seeds,
#                      validation_episodes (choosing the best model), worst (episodes replayed for the figure)
#     robustness       episodes: of each quick preset under its problem's default disturbance;
#                      agents: the preset agents scored under the disturbance (algorithms, seeds);
#                      training (optional): agents trained under it: algorithms, seeds, validation_episodes

# The README's main job: every preset solved; each problem's quick presets x the benchmarked algorithms of
# the quick job, 90 s each, two at a time (under 10 minutes in all); a slice of the tracks: the reference
# policies on a few held-out and disturbed episodes, the quick agents disturbed.
quick:
  curve_points: 100
  wall_clock: 90.0
  training:
    - kind: presets
      presets: quick
      algorithms: {with: [benchmarked, in_quick]}
      seeds: [0]
  tracks:
    generalisation:
      episodes: 10
    robustness:
      episodes: 2
      agents: {algorithms: {with: [benchmarked, on_tracks]}, seeds: [0]}

# Every preset x the benchmarked algorithms x 3 seeds, PPO with the output-layer search on each problem's
# searched presets, a guided method per preset, and the tracks; 5 min per agent, pure RL or guided, on a
# preset or on a track: with --jobs 2 on two cores, about 7.5 hours in all.
full:
  curve_points: 200
  wall_clock: 300.0
  training:
    - kind: presets
      presets: all
      algorithms: {with: [benchmarked]}
      seeds: [0, 1, 2]
    - kind: searched
      seeds: [0, 1, 2]
    - kind: guided
      seeds: [0, 1, 2]
  tracks:
    generalisation:
      episodes: held_out
      training:
        algorithms: {with: [benchmarked, on_tracks]}
        seeds: [0, 1, 2]
        validation_episodes: 10
        worst: 3
    robustness:
      episodes: 20
      agents: {algorithms: {with: [benchmarked, on_tracks]}, seeds: [0, 1, 2]}
      training:
        algorithms: {with: [benchmarked, on_tracks]}
        seeds: [0, 1, 2]
        validation_episodes: 5

# For the fault tests: two 64-step PPO units with tiny networks on the cheapest preset, no curve, no errata.
smoke:
  curve_points: 0
  wall_clock: null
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
