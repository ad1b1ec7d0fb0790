# The suite: every shipped world x task x representation, learned by the one default learner
# (configs/learner.yaml), next to the ablations of it (configs/tasks/ablations/: each task's
# settings before there was one default). `afford experiment experiments/suite --out DIR`
# (add `--backend ray` for a cluster) runs each experiment below into DIR/<name>/ and writes
# DIR/summary.csv (the experiments' rows under a leading `experiment` column) and summary.md.
# Mirrors afford.suite.SuiteConfig; paths are relative to this file.
name: suite                            # label of the suite (summary title)

experiments:                           # experiment configs, run in this order
  - paper.yaml                         # the paper's comparison: forage, forage-red, forage-circle in the foraging world
  - explorer-choice.yaml               # forage-red / forage-circle: the default learner next to their earlier settings
  - minigrid-explorers.yaml            # Minigrid DoorKey: the default learner next to rmax + grouped and posterior + grouped
  - minigrid-fetch.yaml                # Minigrid Fetch: the default learner next to rmax + grouped
  - drive-per-step.yaml               # forage in the foraging world driven the earlier way (actions.drive: per_step)

seeds: 16                              # seeds per (task, representation) of every experiment: >= 16 to choose a default
