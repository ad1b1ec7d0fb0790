# Reuse of the vocabulary, measured (issue 24 item 5; docs/planning.md "Reuse"): forage-red and
# forage-circle learned over the SHARED conditions (one task-free exploration log, learned once
# and used by every task) against conditions learned from that task's OWN experiences only
# (a random-policy log of the same size under the task's own rules and rewards, conditions
# learned from it, then the same train-policy run): the same total budget per task, 2000
# conditions experiences + the task's learning.experiences. The shared log is spent once for
# every task; an own log once per task. Relative paths are relative to this file; mirrors
# afford.experiment.ExperimentConfig.
name: reuse                          # label of the experiment (summary title)

world: ../world/foraging.yaml        # world of every log and train-policy run
conditions: ../conditions.yaml       # GA settings of learn-conditions (the shipped ones)

exploration:                         # the shared, task-free exploration log (row `acquired`)
  experiences: 2000                  # as paper.yaml
  seed: 0                            # seed of its layouts and random policy
  policy: random                     # the paper explores without a task: random
  task: ../tasks/forage-explore.yaml # task-free episode rules (30 actions, 25% start holding)

figure1:                             # Figure 1 is paper.yaml's
  enabled: false                     # no sparse run here

tasks:                               # the tasks that need a split the vocabulary does not have
  - ../tasks/forage-red.yaml         # +1 red, -1 other picks (colour split)
  - ../tasks/forage-circle.yaml      # +1 circles, -0.2 other picks (shape split)

reference:                           # per task: the row whose mean final return is the 95% target
  forage-red: best                   # no hand-designed optimum for these tasks
  forage-circle: best                # the same

expected_splits:                     # the split each task is built to need (summary.md counts seeds)
  forage-red:                        # colour, of the pickable state by pick (eq. 14)
    action: pick                     # as paper.yaml
    kind: reinforcement              # as paper.yaml
    feature: color                   # as paper.yaml
  forage-circle:                     # any split on shape
    feature: shape                   # as paper.yaml

representations:                     # only the learned representation: the comparison is of its conditions
  - acquired                         # over the shared conditions

labellings:                          # acquired again, over each task's own conditions: row `acquired@own`
  - experiences: 2000                # the same size as the shared log: the same total budget
    own: true                        # simulated with the task's own file (its rules and rewards), random policy, seed 0
    name: own                        # the row is acquired@own

seeds: 16                            # seeds per (task, row); `--seeds N` runs fewer
seed_base: 0                         # seeds 0..15
experiences: null                    # each task's learning.experiences (forage-red 1000, forage-circle 300)
