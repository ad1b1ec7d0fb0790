# Ablation: the one default learner with the memoryless greedy policy of eq. 8 (greedy.memory:
# none), the rule before; the default is loops (configs/learner.yaml). Only the greedy policy
# that evaluation runs differs: training is the same, experience for experience. Measured against
# the default in docs/exploration.md, "Memory within an episode".
# Forage for circles: a third task over the SAME learned conditions (no relearning). Picking up a
# circle gives +1 and ends the episode; picking up a square or triangle gives -0.2 and the robot must
# `drop` it. It needs a different task-specific symbol than forage-red: a split on shape(x)
# instead of colour(x) (a third of the objects are circles, so wrong grasps are common).
# Mirrors afford.tasks.TaskConfig.
name: forage-circle-memoryless # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | action (any action; action_name restricts it)
    shape: circle              # only grasping a circle matches this rule
    reward: 1.0                # reward for grasping a circle
  - event: picked              # every other grasp (first match wins, so circles never get here)
    reward: -0.2               # mild penalty for grasping a square or triangle (it stays held until dropped): picking at random is still worth 1/3 - 0.2 * 2/3 > 0, so the robot keeps picking and gathers the experiences the shape split needs (with -1 it stops picking, cf. forage-red)

terminate_when: {shape: circle}  # the episode ends only when a circle is held
gamma: 0.9                     # discount rate of eq. 9; paper silent: 0.9 makes one extra action cost 10% of the reward
max_actions: 20                # actions per episode before truncation (learning and evaluation)
start_holding: false           # the gripper is empty at the start (paper, section 4, assumption i)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:                      # the one default learner (configs/learner.yaml) with the one key below changed
  experiences: 300             # task experiences per run
  greedy:
    memory: none               # the ablation: the memoryless greedy policy, the rule before
