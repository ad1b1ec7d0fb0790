# Which explorer forage-red and forage-circle ship (picked by measurement over 16 seeds, every
# representation of a task exploring alike), and the foraging tasks with the memoryless greedy
# policy (greedy.memory: none) and forage without provisional splits next to the default. Each
# task runs as shipped (explorer: posterior, epsilon 0, split.test: paper, as forage) and with
# the settings it shipped before (configs/tasks/ablations/*-rmax.yaml: explorer rmax with its
# bonus and epsilon, split.test grouped). Run: afford experiment
# configs/experiments/explorer-choice.yaml (16 seeds x 14 tasks x 4 representations). The same
# conditions as the paper experiment (a 2000-experience random log).
name: explorer-choice                # label of the experiment (summary title)

world: ../world/foraging.yaml        # world of the exploration run and of every train-policy run
conditions: ../conditions.yaml       # GA settings of learn-conditions

exploration:                         # the `afford simulate` run the conditions are learned from (as paper.yaml)
  experiences: 2000                  # experiences to log
  seed: 0                            # seed of the layouts and of the random policy
  policy: random                     # random | expert
  task: ../tasks/forage-explore.yaml # episode rules of exploration

figure1:                             # Figure 1 is the paper experiment's
  enabled: false                     # no sparse run here

tasks:                               # each task as shipped and as its posterior variant
  - ../tasks/forage-red.yaml                       # as shipped: posterior sampling + the paper's split test
  - ../tasks/ablations/forage-red-rmax.yaml        # as shipped before: rmax + grouped
  - ../tasks/ablations/forage-red-minblock2.yaml  # ablation: forage-red's settings before the one default learner (min_block 2, plain greedy)
  - ../tasks/forage-circle.yaml                    # as shipped: posterior sampling + the paper's split test
  - ../tasks/ablations/forage-circle-rmax.yaml     # as shipped before: rmax + grouped
  - ../tasks/ablations/forage-red-beta.yaml        # ablation: the one default learner with its earlier reward prior, Beta(1, 1)
  - ../tasks/ablations/forage-circle-beta.yaml     # the same for forage-circle
  - ../tasks/forage.yaml                          # the paper's task, next to its ablation below
  - ../tasks/ablations/forage-memoryless.yaml     # ablation: the one default learner with the memoryless greedy policy (greedy.memory: none)
  - ../tasks/ablations/forage-proven.yaml         # ablation: the one default learner without provisional splits (split.provisional_alpha: 0)
  - ../tasks/ablations/forage-indecisive.yaml     # ablation: the one default learner without decisive reviews (split.decisive: false)
  - ../tasks/ablations/forage-counted.yaml        # ablation: the one default learner without greedy.unchanged (a return to an unchanged observation only counted)
  - ../tasks/ablations/forage-retry.yaml          # ablation: the one default learner without once_per_target (a skill retried on the same object in an episode)
  - ../tasks/ablations/forage-red-memoryless.yaml # the same for forage-red
  - ../tasks/ablations/forage-circle-memoryless.yaml  # the same for forage-circle

reference:                           # every other task's 95% target is its best representation's mean final return
  forage: expert                     # as paper.yaml: the hand-designed expert space
  forage-memoryless: expert          # the same
  forage-proven: expert              # the same
  forage-indecisive: expert          # the same
  forage-counted: expert             # the same
  forage-retry: expert               # the same

expected_splits:                     # as paper.yaml: the split each task is built to need
  forage-red: {action: pick, kind: reinforcement, feature: color}            # the colour split by pick's reward
  forage-red-rmax: {action: pick, kind: reinforcement, feature: color}       # the same
  forage-red-minblock2: {action: pick, kind: reinforcement, feature: color}  # the same
  forage-circle: {feature: shape}                                            # any split on shape
  forage-circle-rmax: {feature: shape}                                       # the same
  forage-red-beta: {action: pick, kind: reinforcement, feature: color}       # the same
  forage-circle-beta: {feature: shape}                                       # the same
  forage: {action: goto, kind: value, feature: size}                         # as paper.yaml: the size split by goto
  forage-memoryless: {action: goto, kind: value, feature: size}              # the same
  forage-proven: {action: goto, kind: value, feature: size}                  # the same
  forage-indecisive: {action: goto, kind: value, feature: size}              # the same
  forage-counted: {action: goto, kind: value, feature: size}                 # the same
  forage-retry: {action: goto, kind: value, feature: size}                   # the same
  forage-red-memoryless: {action: pick, kind: reinforcement, feature: color} # as forage-red
  forage-circle-memoryless: {feature: shape}                                 # as forage-circle

representations:                     # acquired and the baselines that matter for 'best' on these tasks
  - acquired                         # learned outcome conditions + task-specific splits
  - expert                           # the hand-designed 5-state space (expert-style here)
  - discretized:50                   # object attributes binned to 50 mm
  - discretized:100                  # ... 100 mm (the best baseline on both tasks in paper.yaml's runs)

seeds: 16                            # the issue asks for >= 16 seeds to choose a default
seed_base: 0                         # seeds 0..15
experiences: null                    # each task's learning.experiences (forage-red 1000, forage-circle 300)

labellings: []                       # no second labelling
