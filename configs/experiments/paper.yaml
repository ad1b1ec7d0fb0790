# The paper's comparison (section 4) as one `afford experiment` sweep: an exploration run in the
# foraging world, outcome conditions learned from it once, then for every task, representation
# and seed a train-policy run over those SAME conditions; plus a sparse-world run for Figure 1.
# Relative paths are relative to this file. Mirrors afford.experiment.ExperimentConfig.
# The default sizes finish in about 2-3 minutes on 2 cores; `--full` uses the `full:` sizes.
name: paper                          # label of the experiment (summary title)

world: ../world/foraging.yaml        # world of the exploration run and of every train-policy run
conditions: ../conditions.yaml       # GA settings of learn-conditions (exploration and sparse logs)

exploration:                         # the `afford simulate` run the conditions are learned from
  experiences: 2000                  # experiences to log; 2000 gives every condition >= 300 examples
  seed: 0                            # seed of the layouts and of the random policy
  policy: random                     # random | expert; the paper explores without a task: random
  task: ../tasks/forage-explore.yaml # episode rules of exploration (30 actions, 25% start holding); also used by figure1's run

figure1:                             # Figure 1: find predictor convergence in a world where find can fail
  enabled: true                      # false skips the sparse run and Figure 1
  world: ../world/sparse.yaml        # few objects, short camera range: find often fails
  experiences: 2000                  # experiences of the sparse exploration run
  seed: 0                            # seed of its layouts and random policy

tasks:                               # task configs learned over the same conditions (no relearning)
  - ../tasks/forage.yaml             # the paper's task: +1 for any pick (reference: expert)
  - ../tasks/forage-red.yaml         # +1 red, -1 other picks: needs a split on colour
  - ../tasks/forage-circle.yaml      # +1 circles, -0.2 other picks: needs a split on shape

reference:                           # per task name: representation whose mean final return is the 95% target ('best' = the best one)
  forage: expert                     # the paper compares with the hand-designed expert space; unlisted tasks use 'best'

expected_splits:                     # per task name: the split the task is built to need; summary.md counts the seeds that made it
  forage:                            # the paper's split (section 3.2): visible-far state by goto, small vs large
    action: goto                     # find | goto | pick | drop: action whose experiences E_{a,s} are bipartitioned
    kind: value                      # value (eq. 13) | reinforcement (eq. 14); omit a key to accept any
    feature: size                    # a feature the split rule must test (the feature language's names)
  forage-red:                        # +1 / -1 by colour: the immediate reward of pick differs
    action: pick                     # the split is of a "small object in reach" state by pick
    kind: reinforcement              # eq. 14: rewards +1 and -1 differ by more than epsilon
    feature: color                   # the rule tests colour (e.g. color(x) == red)
  forage-circle:                     # +1 / -0.2 by shape: any split on shape (measured: pick by reward or by value, or goto by value)
    feature: shape                   # the rule tests shape (e.g. shape(x) == circle); action and kind left open

targets:                             # per task name: this project's goals, checked in summary.md (afford.summary.Targets; unlisted: no checks)
  forage:                            # the paper's task: the goals of issues 9-14 (README, results)
    first_crossing: 50               # acquired first reaches 95% of the reference within 50 experiences (median over every seed)
    stays_above: 75                  # and stays above from <= 75 (median over every seed)
    none_below_at_500: true          # no acquired seed below 95% at 500 experiences (--full runs 500)
    discretized_below_at_300: 0.8    # every discretization below 80% of the reference's final return at 300 experiences
    states_at_500: 8                 # acquired visits <= 8 states at 500 experiences (mean over seeds)

representations:                     # compared state spaces (paper, section 4)
  - acquired                         # learned outcome conditions + task-specific splits
  - expert                           # the hand-designed 5-state space (forage's; only expert-style for other tasks)
  - discretized:1                    # object attributes, sizes and distances binned to 1 mm
  - discretized:10                   # ... 10 mm
  - discretized:50                   # ... 50 mm
  - discretized:100                  # ... 100 mm

seeds: 5                             # seeds per (task, representation); 5 keeps the default run within 5 minutes on 2 cores
seed_base: 0                         # seeds are seed_base .. seed_base + seeds - 1 (training layouts and exploration RNG)
experiences: null                    # task experiences per train run; null = each task's learning.experiences (300)

labellings:                          # acquired also over conditions from another exploration log, in its own row `acquired@<experiences>`
  - experiences: 5000                # a second log size, its own row; goto.ind: 2000 -> visible(x) (Table 1), 5000 -> distance(x) > 9.30 + an undetermined band (same partition; the drive before gave distance(x) <= 281.6 from 2000); same world, task, policy, seed
    tasks: [forage]                  # the paper's task; the labelling is where its "sudden improvement" shows (measured: unsplit acquired 0.53 vs 0.774)

full:                                # `afford experiment --full`: paper-sized runs (null = keep the value above)
  seeds: 10                          # >= 10 seeds for the mean and 95% bands
  experiences: 500                   # at least 500 per run (states visited at 500); tasks asking for more (forage-red: 1000) keep theirs
  exploration_experiences: 5000      # larger exploration log for the conditions
  figure1_experiences: 5000          # larger sparse log for Figure 1
  labellings:                        # --full learns the main conditions from 5000: the other labelling is the 2000-experience one
    - experiences: 2000              # the default run's labelling (goto.ind = visible(x))
      tasks: [forage]                # the paper's task
