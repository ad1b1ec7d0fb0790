# Ablation: the paper's forage task in the foraging world driven the earlier way
# (configs/world/ablations/foraging-per-step.yaml, `actions.drive: per_step`), next to nothing
# else: compare its summary with the paper experiment's forage rows (the shipped `tick` drive).
# Run: afford experiment experiments/drive-per-step --out DIR. Mirrors
# afford.experiment.ExperimentConfig; paths are relative to this file.
name: drive-per-step                 # label of the experiment (summary title)

world: ../world/ablations/foraging-per-step.yaml   # the earlier drive, every other key as the paper's world
conditions: ../conditions.yaml       # GA settings of learn-conditions

exploration:                         # the `afford simulate` run the conditions are learned from (as paper.yaml)
  experiences: 2000                  # experiences to log
  seed: 0                            # seed of the layouts and of the random policy
  policy: random                     # random | expert
  task: ../tasks/forage-explore.yaml # episode rules of exploration (the foraging world's)

figure1:                             # Figure 1 is the paper experiment's
  enabled: false                     # no sparse run here

tasks:                               # the paper's task only
  - ../tasks/forage.yaml             # +1 for any pick (reference: expert)

reference:                           # per task name: representation whose mean final return is the 95% target
  forage: expert                     # as paper.yaml

expected_splits:                     # as paper.yaml
  forage: {action: goto, kind: value, feature: size}   # the paper's split: visible-far state by goto, small vs large

representations:                     # acquired and the expert it is compared with
  - acquired                         # learned outcome conditions + task-specific splits
  - expert                           # the hand-designed 5-state space
