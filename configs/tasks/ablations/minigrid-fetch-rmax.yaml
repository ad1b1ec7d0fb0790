# Ablation: rmax + grouped split test: what Fetch shipped before the one default.
# Measured against the default learner (configs/learner.yaml) in docs/exploration.md, "One learner".
# Fetch a ball in Minigrid's Fetch world: +1 for picking up a ball, 0 for a key. Every pickup
# ends the episode (Minigrid's Fetch rule), so a wrong pick costs the whole episode. The object is
# named here, in the task file (a filter on type; add `color: ...` for a colour), not in Minigrid's
# mission string, which the agent does not read. The learned vocabulary says whether pick will
# succeed, not whether the object is a ball: the acquired representation must split the
# "pickable object in front" state by pick on type(x) (eq. 14). Mirrors afford.tasks.TaskConfig.
name: minigrid-fetch-rmax      # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | toggled | action | world (see afford.tasks)
    type: ball                 # only picking up a ball matches this rule (filters: type, color, state)
    reward: 1.0                # reward for fetching a ball

terminate_when: {}             # the episode ends when any object is held (Minigrid's Fetch ends it there too)
gamma: 0.9                     # discount rate per skill execution (eq. 9)
max_actions: 20                # skill executions per episode before truncation
start_holding: false           # Minigrid starts empty-handed (required by the minigrid world)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:
  explorer: rmax               # R-max optimism + count bonus + epsilon: the rule these figures were measured with (docs/minigrid.md); posterior (the model default) was not measured here
  experiences: 300             # task experiences per run; measured: the ball split came at 205-235 on 5 seeds (docs/minigrid.md)
  epsilon: 0.1                 # exploration: share of random actions on top of optimism for untried (state, action) pairs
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
