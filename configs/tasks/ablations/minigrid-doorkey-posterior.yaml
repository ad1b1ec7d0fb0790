# Minigrid's DoorKey as an afford task: pick up the key, unlock the door of its colour, go
# through, step onto the goal. The reward is Minigrid's own (1 - 0.9 * steps / max_steps when the
# agent reaches the goal, which ends the episode), so the agent learns the whole chain from a
# single sparse reward. Mirrors afford.tasks.TaskConfig; max_actions counts skill executions.
name: minigrid-doorkey-posterior  # label written into run folders: minigrid-doorkey explored by posterior sampling (a measured variant)

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: world               # Minigrid's own reward (only reaching the goal pays)
    reward: 1.0                # times 1: the task pays what Minigrid pays

terminate_when: null           # holding never ends an episode; Minigrid ends it on the goal (or at max_steps)
gamma: 0.9                     # discount rate per skill execution (eq. 9): the ~8-skill solution keeps 0.9^8 = 43% of the reward
max_actions: 30                # skill executions per episode before truncation (a solution takes 6-12)
start_holding: false           # Minigrid starts empty-handed (required by the minigrid world)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 25                    # evaluate after every this many task experiences (25: 40 points over 1000; the evaluation dominates the run time)
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:
  explorer: posterior          # the variant: posterior sampling, as the foraging tasks
  experiences: 1000            # task experiences per run; measured (5 seeds, 30 layouts): greedy success 65% at 200, 94% at 500, 53% at 1000 (two seeds collapse late; docs/minigrid.md)
  epsilon: 0.0                 # the variant: no random actions (posterior's draws explore)
  bonus: 0.3                   # exploration: tried pairs get bonus * R_max / sqrt(n(s, a)) when choosing (0.3: an action whose estimate is 0.1 low is still retried until n ~ 10)
  bonus_kind: count            # count (above) | ucb: bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)); the forage settings, unchanged
  split:                       # task-specific state splitting (paper 3.2, eq. 13-14)
    enabled: true              # search for splits (acquired representation only; baselines never split)
    test: grouped              # the GA rule list with episode-grouped out-of-fold coverage: the test these figures were measured with (docs/minigrid.md); Minigrid snapshots name no target object, so paper's repeat discount would not apply
    epsilon: 0.05              # eq. 13/14 threshold; paper: "assigned empirically": half the 0.1 that one step of discounting (1 - gamma) takes off a reward of 1
    min_experiences: 8         # |E_{a,s}| needed before (s, a) is examined: fewer gives spurious blocks of 1-2 experiences
    min_block: 3               # each block (and each side the classifier predicts) must hold this many experiences
    coverage: 0.85             # split only if the classifier over source snapshots classifies >= 85% of each block correctly (balanced, out-of-fold; chance is 50%); the forage setting
    folds: 5                   # coverage is measured out-of-fold, folds = whole episodes (5-fold; leave-one-episode-out when fewer episodes): a rule that memorises a few experiences or one layout does not count
    every: 5                   # search for splits every this many experiences (each search may train a few small GAs)
    retry_growth: 1.25         # a rejected (state, action, kind) is re-examined once |E_{a,s}| grew by 25%
    max_splits: 8              # safety bound on splits per run
    ga:                        # GA of the split classifier (afford.conditions.gaconfig.GAConfig): small and general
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
