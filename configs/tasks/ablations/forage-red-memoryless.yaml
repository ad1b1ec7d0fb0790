# Ablation: the one default learner with the memoryless greedy policy of eq. 8 (greedy.memory:
# none), the rule before; the default is loops (configs/learner.yaml). Only the greedy policy
# that evaluation runs differs: training is the same, experience for experience. Measured against
# the default in docs/exploration.md, "Memory within an episode".
# Forage for red objects: a new task over the SAME learned conditions (no relearning). Picking up
# a red object gives +1 and ends the episode; picking up any other object gives -1 and the robot
# must `drop` it to continue. The learned vocabulary cannot see colour, so the acquired
# representation has to discover a reinforcement-interval split (eq. 14) of the "small object
# within reach" state by pick, on colour(x). Mirrors afford.tasks.TaskConfig.
name: forage-red-memoryless    # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | action (any action; action_name restricts it)
    color: red                 # only grasping a red object matches this rule
    reward: 1.0                # reward for grasping a red object
  - event: picked              # every other grasp (first match wins, so red never gets here)
    reward: -1.0               # penalty for grasping a non-red object (the robot then holds it and must drop it)

terminate_when: {color: red}   # the episode ends only when a red object is held; a wrong object stays in the gripper until dropped
gamma: 0.9                     # discount rate of eq. 9; paper silent: 0.9 makes one extra action cost 10% of the reward
max_actions: 20                # actions per episode before truncation (learning and evaluation)
start_holding: false           # the gripper is empty at the start (paper, section 4, assumption i)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:                      # the one default learner (configs/learner.yaml) with the one key below changed
  experiences: 1000            # task experiences per run: a -1 for most picks makes the agent stop picking early, so evidence for the colour split accumulates slowly (measured: split on 0/5 seeds at 500, 2/5 at 1000)
  greedy:
    memory: none               # the ablation: the memoryless greedy policy, the rule before
