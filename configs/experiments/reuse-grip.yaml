# Reuse across worlds, measured (issue 24 item 5; docs/planning.md "Reuse"): forage in a world
# whose gripper takes objects up to 180 mm (configs/world/foraging-grip.yaml; the shipped world:
# 250 mm), over conditions learned in the SHIPPED world (row `acquired@shipped-world`: pick.pre
# says size <= ~250, wrong here; the task's splits must correct it) against conditions
# RE-LEARNED in this world (row `acquired`: a 2000-experience exploration log here). The
# experience at which each run's size split came is in its state_space.json;
# bench/reuse.py prints both. Relative paths are relative to this file.
name: reuse-grip                     # label of the experiment (summary title)

world: ../world/foraging-grip.yaml   # the world of every train-policy run (and of the re-learned log)
conditions: ../conditions.yaml       # GA settings of learn-conditions (the shipped ones)

exploration:                         # the re-learning log, in this world (row `acquired`)
  experiences: 2000                  # as paper.yaml
  seed: 0                            # seed of its layouts and random policy
  policy: random                     # random, as the paper
  task: ../tasks/forage-explore.yaml # task-free episode rules

figure1:                             # Figure 1 is paper.yaml's
  enabled: false                     # no sparse run here

tasks:                               # the paper's task
  - ../tasks/forage.yaml             # +1 for any pick

reference:                           # per task: the row whose mean final return is the 95% target
  forage: best                       # the better of the two rows

expected_splits:                     # a split on size (a corrected grip limit or the value split)
  forage:                            # any action and kind
    feature: size                    # the rule tests size(x)

representations:                     # the learned representation only
  - acquired                         # over conditions re-learned in this world

labellings:                          # acquired over the shipped world's conditions: row `acquired@shipped-world`
  - experiences: 2000                # paper.yaml's exploration log, in the shipped world
    world: ../world/foraging.yaml    # the shipped world (grip limit 250 mm)
    name: shipped-world              # the row is acquired@shipped-world

seeds: 16                            # seeds per row; `--seeds N` runs fewer
seed_base: 0                         # seeds 0..15
experiences: 1000                    # task experiences per run: more than forage's 300, room for the splits that correct the threshold
