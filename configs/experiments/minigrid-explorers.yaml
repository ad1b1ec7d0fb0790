# Which explorer minigrid-doorkey ships: as shipped (rmax + count bonus + epsilon 0.1) and
# explored by posterior sampling (configs/tasks/ablations/minigrid-doorkey-posterior.yaml), every
# representation alike. Run: afford experiment configs/experiments/minigrid-explorers.yaml
# (16 seeds, 130 jobs, 294 s on 2 cores; docs/minigrid.md has the result). Otherwise as minigrid.yaml.
name: minigrid-explorers             # label of the experiment (summary title)

world: ../world/minigrid-doorkey.yaml   # world of the exploration run and of every train-policy run
conditions: ../conditions.yaml       # GA settings of learn-conditions (the shipped ones)

exploration:                         # the `afford simulate` run the conditions are learned from
  experiences: 10000                 # experiences to log; 3000 left find.ind, find.pre and toggle.pre at 97-99% held-out (GA variance on few door openings), 10000 puts every condition >= 99% (docs/minigrid.md)
  seed: 0                            # seed of the layouts and of the random policy
  policy: random                     # random | expert; the paper explores without a task: random
  task: ../tasks/minigrid-explore.yaml   # episode rules of exploration (40 skills, never starting with an object held)

figure1:                             # Figure 1 (find predictor convergence in the sparse foraging world)
  enabled: false                     # not part of the Minigrid comparison

tasks:                               # task configs learned over the same conditions (no relearning)
  - ../tasks/minigrid-doorkey.yaml   # key -> unlock -> goal, Minigrid's own sparse reward, learned by the one default learner (configs/learner.yaml)
  - ../tasks/ablations/minigrid-doorkey-rmax.yaml        # ablation: what DoorKey shipped before (rmax + grouped split test, plain greedy)
  - ../tasks/ablations/minigrid-doorkey-posterior.yaml   # ablation: posterior sampling + the grouped split test
  - ../tasks/ablations/minigrid-doorkey-beta.yaml        # ablation: the one default learner with its earlier reward prior, Beta(1, 1)
  - ../tasks/ablations/minigrid-doorkey-memoryless.yaml  # ablation: the one default learner with the memoryless greedy policy (greedy.memory: none)
  - ../tasks/ablations/minigrid-doorkey-episode.yaml     # ablation: the one default learner with the greedy memory before (greedy.memory: episode)

reference:                           # per task name: representation whose mean final return is the 95% target
  minigrid-doorkey: best             # no hand-designed optimum: the best representation's mean final return
  minigrid-doorkey-rmax: best        # the same
  minigrid-doorkey-posterior: best   # the same
  minigrid-doorkey-beta: best        # the same
  minigrid-doorkey-memoryless: best  # the same
  minigrid-doorkey-episode: best     # the same

expected_splits:                     # per task name: the split the task is built to need; summary.md counts the seeds that made it
  minigrid-doorkey:                  # the learned vocabulary does not tell the key from the door far away
    action: goto                     # the "object visible, not in front" state, split by goto
    kind: value                      # value (eq. 13): going to the key is worth more than going to the locked door
    feature: type                    # the rule tests type(x) (or state(x)); e.g. type(x) == key
  minigrid-doorkey-rmax:             # the same split
    action: goto                     # as above
    kind: value                      # as above
    feature: type                    # as above
  minigrid-doorkey-posterior:        # the same split
    action: goto                     # as above
    kind: value                      # as above
    feature: type                    # as above
  minigrid-doorkey-beta:             # the same split
    action: goto                     # as above
    kind: value                      # as above
    feature: type                    # as above
  minigrid-doorkey-memoryless:       # the same split
    action: goto                     # as above
    kind: value                      # as above
    feature: type                    # as above
  minigrid-doorkey-episode:          # the same split
    action: goto                     # as above
    kind: value                      # as above
    feature: type                    # as above

representations:                     # compared state spaces
  - acquired                         # learned outcome conditions + task-specific splits
  - symbolic:1                       # held object, closest object's type/colour/state, distance per cell, in front, cell ahead clear
  - symbolic:3                       # ... distance binned to 3 cells
  - view                             # Minigrid's raw symbolic observation (7x7 image + direction), at the level of skills

seeds: 16                            # seeds per (task, representation): >= 16 to choose an explorer
seed_base: 0                         # seeds are seed_base .. seed_base + seeds - 1 (training layouts and exploration RNG)
experiences: null                    # task experiences per train run; null = the task's learning.experiences (1000)

full:                                # `afford experiment --full`: larger runs (null = keep the value above)
  seeds: 10                          # 10 seeds for the mean and 95% bands
  experiences: 2000                  # at least 2000 task experiences per run
  exploration_experiences: 10000     # larger exploration log for the conditions
  figure1_experiences: null          # Figure 1 is disabled
