# The comparison of section 4 in Minigrid's Fetch (`pip install 'afford[minigrid]'`): an
# exploration run with random skills in Fetch-8x8-N3, outcome conditions learned from it once,
# then for every representation and seed a train-policy run of the Fetch task (+1 for picking a
# ball; every pickup ends the episode) over those SAME conditions. Companion of
# experiments/minigrid.yaml (DoorKey); docs/minigrid.md has the figures. Relative paths are
# relative to this file. Mirrors afford.experiment.ExperimentConfig. Measured 159 s on 2 loaded cores.
name: minigrid-fetch                 # label of the experiment (summary title)

world: ../world/minigrid-fetch.yaml  # world of the exploration run and of every train-policy run
conditions: ../conditions.yaml       # GA settings of learn-conditions (the shipped ones)

exploration:                         # the `afford simulate` run the conditions are learned from
  experiences: 3000                  # experiences to log: every Fetch episode ends at its first pickup, so many short episodes; 3000 gives every condition that occurs (docs/minigrid.md)
  seed: 0                            # seed of the layouts and of the random policy
  policy: random                     # random | expert; the paper explores without a task: random
  task: ../tasks/minigrid-explore.yaml   # episode rules of exploration (40 skills, never starting with an object held)

figure1:                             # Figure 1 (find predictor convergence in the sparse foraging world)
  enabled: false                     # not part of the Minigrid comparison

tasks:                               # task configs learned over the same conditions (no relearning)
  - ../tasks/minigrid-fetch.yaml     # pick a ball (not a key); a wrong pick ends the episode with 0
  - ../tasks/ablations/minigrid-fetch-rmax.yaml   # ablation: what Fetch shipped before the one default learner (rmax + grouped split test, plain greedy)
  - ../tasks/ablations/minigrid-fetch-beta.yaml   # ablation: the one default learner with its earlier reward prior, Beta(1, 1)
  - ../tasks/ablations/minigrid-fetch-memoryless.yaml   # ablation: the one default learner with the memoryless greedy policy (greedy.memory: none)
  - ../tasks/ablations/minigrid-fetch-unpooled.yaml     # ablation: the one default learner testing each state's pick experiences alone (split.pooled: false)

reference:                           # per task name: representation whose mean final return is the 95% target
  minigrid-fetch: best               # no hand-designed optimum: the best representation's mean final return
  minigrid-fetch-rmax: best          # the same
  minigrid-fetch-beta: best          # the same
  minigrid-fetch-memoryless: best    # the same
  minigrid-fetch-unpooled: best      # the same

expected_splits:                     # per task name: the split the task is built to need; summary.md counts the seeds that made it
  minigrid-fetch:                    # the learned vocabulary says pick will succeed, not whether x is a ball
    action: pick                     # the "pickable object in front" state, split by pick
    kind: reinforcement              # reward (eq. 14): picking a ball pays 1, a key 0
    feature: type                    # the rule tests type(x); e.g. type(x) == ball
  minigrid-fetch-rmax:               # the same split
    action: pick                     # as above
    kind: reinforcement              # as above
    feature: type                    # as above
  minigrid-fetch-beta:               # the same split
    action: pick                     # as above
    kind: reinforcement              # as above
    feature: type                    # as above
  minigrid-fetch-memoryless:         # the same split
    action: pick                     # as above
    kind: reinforcement              # as above
    feature: type                    # as above
  minigrid-fetch-unpooled:           # the same split
    action: pick                     # as above
    kind: reinforcement              # as above
    feature: type                    # as above

representations:                     # compared state spaces
  - acquired                         # learned outcome conditions + task-specific splits
  - symbolic:1                       # held object, closest object's type/colour/state, distance per cell, in front, cell ahead clear
  - symbolic:3                       # ... distance binned to 3 cells
  - view                             # Minigrid's raw symbolic observation (7x7 image + direction), at the level of skills

seeds: 5                             # seeds per (task, representation)
seed_base: 0                         # seeds are seed_base .. seed_base + seeds - 1 (training layouts and exploration RNG)
experiences: null                    # task experiences per train run; null = the task's learning.experiences (300)

full:                                # `afford experiment --full`: larger runs (null = keep the value above)
  seeds: 10                          # 10 seeds for the mean and 95% bands
  experiences: 2000                  # at least 2000 task experiences per run
  exploration_experiences: 10000     # larger exploration log for the conditions
  figure1_experiences: null          # Figure 1 is disabled
