# Settings of `afford learn-conditions` (afford.conditions.learn.ConditionsConfig): learning the
# outcome predictors C_a^pre and indicators C_a^ind (paper eq. 3-6) from experience logs with a
# genetic algorithm over rule lists (paper 2.1).

held_out: 0.2          # share of each action's experiences kept out of training to measure held-out accuracy (20%: enough test data, most data still trains)
tau: 0.9               # purity threshold: a rule region whose majority outcome share is below tau is labelled undetermined (paper 2.2); 0.9 keeps 90%-reliable regions definite, 0.5 disables undetermined
prune_alpha: 0.05      # significance pruning of chance conjuncts after the GA (afford.conditions.bands): a test or rule stays only if McNemar's exact test rejects "it does not help" at this family-wise level (Bonferroni); 0.05 removes min_sonar > 0.016-style conjuncts (docs/noise.md) and leaves the noise-free conditions as they were; 0 = off
prune_min: 300         # the pruning is skipped below this many training samples: on Figure 1's small prefixes (10-200 samples) the Bonferroni-corrected test also removes real tests (goto.pre's visible(x) at 50 samples); the chance conjuncts of issue 14 appear at ~570
prune_rules: true      # the pruning may remove whole rules too: at 5 mm noise it removes a GA rule over a 5 mm size sliver whose distance <= 658.8 is 32% off the reach (docs/noise.md)
band_tau: 0.95         # undetermined band at a noisy numeric threshold: readings where neither side's outcome is 95% reliable are labelled undetermined (paper 2.2); 0.95 measured: pick.pre >= 99.5% where determined at 20 mm noise, 3-8% undetermined (0.9: 99.3-99.6%), no band on noise-free data; 0.5 = off (docs/noise.md)
band_min: 2            # a band is added only if it holds at least this many training samples the threshold misclassifies (one stray sample opens no band)
band_method: both      # band estimate: the hull of a logistic fit across the threshold (its centre becomes the shown threshold) and a monotone (isotonic) purity estimate; "both" absorbed the most test errors at 20 mm (docs/noise.md); logistic | isotonic | both
seed: 0                # seed of the held-out split and of the GA (overridden by --seed); same seed -> same rules

ga:                    # genetic algorithm (afford.conditions.gaconfig.GAConfig), run once per condition
  population: 60       # rule lists per generation; 60 finds the Table 1 conditions reliably and keeps 8 conditions x 5k experiences well under 30 s
  generations: 120     # upper bound on generations; rarely reached because of `patience`
  patience: 30         # stop when the best fitness has not improved for this many generations (the conditions are small, they converge early)
  tournament: 3        # tournament size of parent selection: mild selection pressure, keeps diversity
  elite: 2             # best rule lists copied unchanged into the next generation (never lose the best)
  crossover: 0.6       # probability a child is made by one-point crossover of two parents' rule lists (else mutation of one parent)
  random_share: 0.1    # share of fresh random rule lists every generation (paper 2.1: random rules help escape local optima)
  max_rules: 10        # maximum rules in a rule list; Table 1 needs at most 2, the 6-bit multiplexer 4-5
  max_tests: 4         # maximum tests in one rule (pick.pre needs 3: visible, size, distance)
  init_rules: 3        # maximum rules in a fresh random rule list
  rule_penalty: 0.01   # fitness cost per rule: a rule must classify about rule_penalty*N/2 more samples correctly to be kept (fewer, more general rules)
  test_penalty: 0.002  # fitness cost per test (prefers more general rules)
  refine_every: 10     # exact threshold refinement + pruning of the best rule list every N generations (0: only at the end); thresholds land between the nearest samples of the true boundary
  islands: 2           # independent populations with ring migration of their best (issue 14); 2 doubles the GA's work (8 conditions x 5k experiences still ~ 5 s) and makes a stuck population much rarer
  migrate_every: 10    # every 10 generations each island's best replaces the worst list of the next island
  beam: 8              # beam width of the covering start lists and the targeted-covering mutation (0: neither); 8 solves the 11-bit multiplexer in one fit for 10 of 10 seeds (bench/conditions.py)
  significance: 1.5    # keep a threshold instead of a boolean test (bearing(x) > -0.51 vs visible(x)) only if it wins > 1.5 sqrt(n) of the n samples whose prediction the swap changes (a sign test, ~7% one-sided): one or two lucky samples do not become a threshold, while 4 of 4 (goto.ind at 5k, bench/conditions.py) do; 2 already drops that one
  rule_crossover: 0.5  # half the crossovers exchange whole rules (uniform over rules, order kept) instead of cutting both lists once
