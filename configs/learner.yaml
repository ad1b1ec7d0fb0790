# How the agent learns a task online: exploration, the model's planning and task-specific
# splitting (paper 3.1-3.2). ONE default for every world and task: a task file says what the
# task is (rewards, episode rules, its budget `learning.experiences`, evaluation) and nothing of
# how it is learned. These are the code defaults of afford.policy.config.LearningConfig (a test
# keeps this file and the code equal); `afford config show learner` prints it.
#
# A task file may still set any of these keys under `learning:`: that is an ablation, not a
# default (the shipped ones are configs/tasks/ablations/*.yaml, each measured by an experiment).
#
# Chosen by measurement over every shipped task (docs/exploration.md, docs/splitting.md): the
# rule the foraging tasks were measured with; the Minigrid tasks learn with it too since the
# per-task choices were removed (docs/minigrid.md, "One learner").
experiences: 300             # task experiences per run
explorer: posterior          # exploration rule, the same for every representation (afford/policy/explore.py): posterior = posterior sampling over the learned model (keys under posterior:) | rmax = R-max optimism for untried pairs + the bonus below + epsilon (the rule before) | mbie = MBIE-EB; measured by bench/explorers.py (16 seeds x 500, median first crossing of 95% of expert, 2000 / 5000-experience labelling): posterior 100 / 100 (0 and 1 of 16 seeds below 95% at 500), rmax 95 / 165 (1 and 3 of 16 below); docs/exploration.md
epsilon: 0.0                 # share of uniformly random actions before the explorer chooses; 0 with posterior (its draws explore; measured with 0); rmax used 0.1
bonus: 0.3                   # exploration: tried pairs get bonus * R_max / sqrt(n(s, a)) when choosing (0.3: an action whose estimate is 0.1 low is still retried until n ~ 10)
bonus_kind: count            # count (above) | ucb: bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)); measured on forage (12 seeds, 150 exps): count reaches 95% on 9/12 at mean 83, ucb 0.3 on 9/12 at mean 91
once_per_target: true        # in one episode the explorer takes a skill at most once from one state on one target object (the snapshot's optional `target`, the split test's unit) while another skill is left: a second try on the same object adds no unit of evidence to any split of the pair (forage-circle: pick a wrong object, drop it, pick it again). false: the rule before. Measured (docs/exploration.md, "Once per target", 16 seeds): forage's size split at a median of 80 -> 55 experiences, first crossing / stays above 90 / 90 -> 60 / 60 (both labellings); forage-circle's shape split 215 (14/16) -> 175 (16/16), final return at 300 0.396 -> 0.479; worlds without targets (Minigrid) unchanged
posterior:                   # explorer: posterior only (Dirichlet transitions, Beta or Gaussian rewards)
  prior_count: 1.0           # total Dirichlet prior mass over the |S| + 1 outcomes of a pair: one pseudo-experience, so a pair tried n times puts ~1/(n+1) on outcomes never seen
  reward_prior: pooled       # pooled: Beta of strength 2 centred on the pooled reward rate of every experience so far (rescaled to [0, 1], Laplace-smoothed), so an untried or rarely tried pair of a sparse task is worth that sparse rate, not 1/2 | beta: Beta(1, 1) (the rule before; its optimism over many pairs kept DoorKey agents wandering) | gaussian: one pseudo-observation at the middle of the reward range, known variance. Measured (docs/exploration.md, "The reward prior"): DoorKey 12 seeds final success 0.903 vs 0.875, forage first crossing median 100 vs 110 (16 seeds), forage-red / forage-circle within the intervals (16 seeds), Fetch 0.446 vs 0.460
  untried: prior             # prior: an untried pair is a prior draw | optimistic: R_max / (1 - gamma) as rmax (try each pair once, sample among tried ones)
  resample: step             # step: a new MDP after every experience | episode: one per episode (PSRL proper; also after a split or on a new state); measured on expert (4 seeds x 200): first 95% at 30 with step, 115-130 per episode (a bad draw repeats one action for a whole episode)
mbie:                        # explorer: mbie only
  beta: 0.3                  # bonus beta * (R_hi - R_lo) / sqrt(n(s, a)) inside the value-iteration backup (the rmax count bonus's 0.3, propagated)
split:                       # task-specific state splitting (paper 3.2, eq. 13-14)
  enabled: true              # search for splits (acquired representation only; baselines never split)
  epsilon: 0.05              # eq. 13/14 threshold; paper: "assigned empirically": half the 0.1 that one step of discounting (1 - gamma) takes off a reward of 1
  min_experiences: 8         # |E_{a,s}| needed before (s, a) is examined: fewer gives spurious blocks of 1-2 experiences
  min_block: 3               # each block (and each side the classifier predicts) must hold this many experiences
  test: paper                # paper: the best one-test symbol (1 rule, 1 test), coverage in-sample over units = target object x episode, plus a permutation test; grouped: the GA's rule list, coverage out-of-fold with whole episodes as folds. Measured (docs/splitting.md, 8 seeds x 300): paper splits on size at median 80 with a find split on 1/8 seeds, grouped at 72.5 with find splits on 3/8, at ~15x the CPU
  alpha: 0.01                # paper: significance of the max-statistic permutation test (corrected for the search over every feature and threshold); 0.05 split at median 65 but made find splits on 3/8 seeds
  permutations: 999          # paper: permutations of that test (p >= 1/1000): with 199 the Monte Carlo error of p near alpha 0.01 (+-0.007) decided forage-red's colour split
  provisional_alpha: 0.05     # paper: a covered one-test symbol at 0.01 < p <= 0.05 is split provisionally (the agent acts on it at once) and tested again on its parent's experiences each time they grow by retry_growth: confirmed at p <= alpha, merged back when it fails 0.05 (0: splits wait for alpha, the rule before). Measured on every shipped task, 16 seeds (docs/splitting.md, "Provisional splits"): forage first crossing 95 / 100 -> 90 / 90 and stays above 110 / 100 -> 90 / 90 (2000 / 5000 labelling), forage-red's colour split at a median of 372 (412), forage-circle's shape split at 215 on 14/16 (255, 13/16), DoorKey and Fetch within noise; 0.1 and 0.2 were faster still on forage but ended lower (0.829, 0.824) and kept more spurious splits; with once_per_target, 0.1 reaches forage's 50 / 50 but forage-circle ends at 0.439 against 0.479 (its shape split blocked by provisional find splits on 2/16 seeds)
  grow: true                 # paper: when the one-test symbol is significant but short of coverage, try the GA's rule list (ga: below)
  coverage: 0.85             # split only if the classifier over source snapshots classifies >= 85% of each block correctly (balanced, so chance is 50%; paper: in-sample over units, grouped: out-of-fold): goto fails ~10% of the time for reasons no snapshot shows, so 0.9 rejects the real split for too long
  folds: 5                   # grouped: coverage is measured out-of-fold, folds = whole episodes (5-fold; leave-one-episode-out when fewer episodes): a rule that memorises a few experiences or one layout does not count
  every: 5                   # search for splits every this many experiences (each search may train a few small GAs)
  retry_growth: 1.25         # a rejected (state, action, kind) is re-examined once |E_{a,s}| grew by 25%
  pooled: true               # when no state has a split of its own, pool an action's reward experiences (eq. 14) over every state where it both paid and did not, run the same test (paper) on them, and split each such state the symbol covers by it: in Fetch a pickup ends the episode, so 300 experiences leave each of the 4-5 "object in front" states 4-6 pickups, fewer than min_experiences. Measured (16 seeds, bench/greedy_memory.py): Fetch success 0.543 -> 0.714 on 100 layouts; DoorKey and forage within +-0.002 (no pooled split in forage)
  decisive: true             # merge back a split once the greedy policy (eq. 8) with it merged acts the same in every state (both children act as the parent would), reviewed each time its parent's experiences grow by retry_growth; a symbol merged so is split again only when the split would change a greedy action; the paper is silent (its splits are never undone). Measured (docs/splitting.md, "Decisive splits", 16 seeds): forage seeds with a spurious split standing at the end 2 / 2 -> 1 / 0 (2000 / 5000 labelling; 0 of 10 in afford experiment --full, was 2), crossing and returns unchanged; forage-red, forage-circle, DoorKey and Fetch within 0.005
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
    islands: 1               # one population: a split rule is small (GAConfig's defaults are the rule learner's search; the split classifier keeps the plain GA, its own choice)
    migrate_every: 10        # ring migration between islands every N generations (no effect with 1 island)
    beam: 0                  # no beam-search start lists or relational tests: the split classifier's GA is the plain one
    significance: 0.0        # only a boolean test with the same mask replaces a numeric one
    rule_crossover: 0.0      # one-point crossover only
greedy:                      # the greedy policy (eq. 8) that evaluation measures and policy.yaml records
  pessimism: 0.0             # 0: the plain Q of eq. 9 (the paper's). > 0: act on a lower-confidence Q, value iteration on the mean reward minus pessimism * (R_hi - R_lo) / sqrt(n(s, a)), untried pairs 0; exploration unchanged. Measured on DoorKey at 0.3 (docs/exploration.md, "The greedy policy"): it ends a pick -> drop loop on a pair tried once, but two of five seeds end lower, so the default stays the paper's
  memory: loops              # loops: each time the evaluation episode came back to an internal state with nothing gained (no positive reward), L skills after it left it with skill b, counts as one more experience of (state, b) that came back after L steps (discounted gamma^L), the state's value is solved again with it, a skill the episode saw come back more often than training tried it is worth 0, and among the skills within near of the best (worth more than 0) the one that came back least is taken (afford/policy/greedy.py) | episode: a return counts as a stay of one step, ties to the skill that came back least (the rule before; the ablation minigrid-doorkey-episode) | stays: only a skill that left the state as it was at once | none: the memoryless greedy policy of eq. 8 (the paper's; the ablations *-memoryless). Measured (docs/exploration.md, "Loops", 16 seeds, the same training runs): DoorKey seeds keeping >= 90% of their best success 13 -> 15 of 16 (2000-experience log), 13 -> 14 (10 000); Fetch 12 -> 13; final success and return within 0.01 everywhere
  unchanged: true            # with a memory: a skill that came back at once (the next decision), nothing gained, to the very feature row it left is worth 0 while the episode sees that row (acquired only: the baselines have no rows); a longer loop is only counted, as loops counts it. The paper is silent. Measured (docs/exploration.md, "Unchanged observations", 16 seeds, the same training runs): seeds keeping >= 90% of their best success, forage 5 -> 12 of 16, forage-circle 6 -> 8, DoorKey 15 -> 15 (2000-experience logs) and 14 -> 14 (10 000), Fetch 13 -> 13; lower at 9 of Fetch's 496 evaluation points and at most 5 of the others', by one episode at most. false: the rule before (ablation forage-counted)
  near: 0.05                 # memory loops: after a return, skills whose value is within near * (R_hi - R_lo) of the best are taken in the order of fewest returns; the paper is silent (it has no memory). 0.05: DoorKey's values differ by about 0.04 per step of discount; near 0 (the gamma^L count alone) kept 13 of 16 DoorKey seeds (docs/exploration.md)
