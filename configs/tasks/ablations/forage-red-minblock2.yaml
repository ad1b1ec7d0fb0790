# Ablation: min_block 2: what forage-red shipped before the one default.
# Measured against the default learner (configs/learner.yaml) in docs/exploration.md, "One learner".
# Forage for red objects: a new task over the SAME learned conditions (no relearning). Picking up
# a red object gives +1 and ends the episode; picking up any other object gives -1 and the robot
# must `drop` it to continue. The learned vocabulary cannot see colour, so the acquired
# representation has to discover a reinforcement-interval split (eq. 14) of the "small object
# within reach" state by pick, on colour(x). Mirrors afford.tasks.TaskConfig.
name: forage-red-minblock2     # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | action (any action; action_name restricts it)
    color: red                 # only grasping a red object matches this rule
    reward: 1.0                # reward for grasping a red object
  - event: picked              # every other grasp (first match wins, so red never gets here)
    reward: -1.0               # penalty for grasping a non-red object (the robot then holds it and must drop it)

terminate_when: {color: red}   # the episode ends only when a red object is held; a wrong object stays in the gripper until dropped
gamma: 0.9                     # discount rate of eq. 9; paper silent: 0.9 makes one extra action cost 10% of the reward
max_actions: 20                # actions per episode before truncation (learning and evaluation)
start_holding: false           # the gripper is empty at the start (paper, section 4, assumption i)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:
  experiences: 1000            # task experiences per run: a -1 for most picks makes the agent stop picking early, so evidence for the colour split accumulates slowly (measured: split on 0/5 seeds at 500, 2/5 at 1000)
  explorer: posterior          # exploration rule, the same for every representation (afford/policy/explore.py): posterior sampling, as forage (rmax = R-max optimism + the bonus below + epsilon | mbie). Measured by `afford experiment configs/experiments/explorer-choice.yaml` (16 seeds, against this task's previous rmax + grouped, configs/tasks/ablations/forage-red-rmax.yaml): acquired 0.374 (CI 0.338..0.411), colour split on 16/16 seeds, vs rmax + grouped 0.243 (0.148..0.338), 12/16; discretized:100 0.118 vs 0.124
  epsilon: 0.0                 # share of uniformly random actions before the explorer chooses: 0 with posterior (its draws explore; the rmax variant used 0.3)
  bonus: 0.6                   # rmax only: exploration: scale of the UCB bonus below; with a reward range of 2 a pick whose mean is -0.5 is still retried every few dozen visits of its state
  bonus_kind: ucb              # rmax only: bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)) on every pair (count: bonus * R_max / sqrt(n)); measured with `afford experiment` (seeds 0-4, 1000 exps): colour split on 4/5 seeds with ucb 0.6, 2/5 with count 0.3 (8 seeds: 7/8 vs 4/8), because a count bonus cannot outweigh a -0.5 estimate and pick is abandoned
  posterior:                   # explorer: posterior only (Dirichlet transitions, Beta or Gaussian rewards)
    prior_count: 1.0           # total Dirichlet prior mass over the |S| + 1 outcomes of a pair: one pseudo-experience, so a pair tried n times puts ~1/(n+1) on outcomes never seen
    reward_prior: beta         # beta: Beta(1, 1) on rewards rescaled to [0, 1] (fractional successes) | gaussian: one pseudo-observation at the middle of the reward range, known variance
    untried: prior             # prior: an untried pair is a prior draw | optimistic: R_max / (1 - gamma) as rmax (try each pair once, sample among tried ones)
    resample: step             # step: a new MDP after every experience | episode: one per episode (PSRL proper; also after a split or on a new state); measured on expert (4 seeds x 200): first 95% at 30 with step, 115-130 per episode (a bad draw repeats one action for a whole episode)
  mbie:                        # explorer: mbie only
    beta: 0.3                  # bonus beta * (R_hi - R_lo) / sqrt(n(s, a)) inside the value-iteration backup (the rmax count bonus's 0.3, propagated)
  split:                       # task-specific state splitting (paper 3.2, eq. 13-14)
    enabled: true              # search for splits (acquired representation only; baselines never split)
    epsilon: 0.05              # eq. 13/14 threshold; paper: "assigned empirically": half the 0.1 that one step of discounting (1 - gamma) takes off a reward of 1
    min_experiences: 8         # |E_{a,s}| needed before (s, a) is examined: fewer gives spurious blocks of 1-2 experiences
    min_block: 2               # each block must hold this many experiences; 2 (forage: 3): red picks end the episode, so red experiences are rare
    test: paper                # paper: the best one-test symbol, coverage in-sample over units (target object x episode), plus a permutation test | grouped: the GA rule list, out-of-fold over episodes (the rmax variant's); measured with the explorer above (explorer-choice.yaml)
    alpha: 0.01                # paper: significance of the max-statistic permutation test (corrected for the search over every feature and threshold); 0.05 split at median 65 but made find splits on 3/8 seeds
    permutations: 999          # paper: permutations of that test (p >= 1/1000): with 199 the Monte Carlo error of p near alpha 0.01 (+-0.007) decided forage-red's colour split
    grow: true                 # paper: when the one-test symbol is significant but short of coverage, try the GA's rule list (ga: below)
    coverage: 0.85             # split only if the classifier over source snapshots classifies >= 85% of each block correctly (balanced, so chance is 50%; paper: in-sample over units, grouped: out-of-fold): goto fails ~10% of the time for reasons no snapshot shows, so 0.9 rejects the real split for too long
    folds: 5                   # grouped: coverage is measured out-of-fold, folds = whole episodes (5-fold; leave-one-episode-out when fewer episodes): a rule that memorises a few experiences or one layout does not count
    every: 5                   # search for splits every this many experiences (each search may train a few small GAs)
    retry_growth: 1.25         # a rejected (state, action, kind) is re-examined once |E_{a,s}| grew by 25%
    max_splits: 8              # safety bound on splits per run
    ga:                        # GA of the split classifier (grouped; paper when it grows) (afford.conditions.gaconfig.GAConfig): small and general
      population: 30           # rule lists per generation
      generations: 30          # maximum generations (a split rule has at most 2 x 2 tests: converges fast)
      patience: 8              # stop after this many generations without improvement
      tournament: 3            # tournament size of parent selection
      elite: 2                 # best rule lists copied unchanged
      crossover: 0.6           # probability a child is made by crossover
      random_share: 0.1        # share of fresh random rule lists each generation (paper 2.1)
      max_rules: 2             # a split symbol is one or two rules: general, not memorised
      max_tests: 2             # tests per rule
      init_rules: 2            # rules in a fresh random rule list
      rule_penalty: 0.02       # fitness cost per rule (pressure towards general rules)
      test_penalty: 0.005      # fitness cost per test
      refine_every: 10         # refine thresholds of the best rule list every N generations
      islands: 1               # the plain GA the split classifier was measured with (GAConfig's defaults are the rule learner's search)
      beam: 0                  # no beam-search start lists or relational tests
      significance: 0.0        # only a boolean test with the same mask replaces a numeric one
      rule_crossover: 0.0      # one-point crossover only
