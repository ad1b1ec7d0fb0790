# Ablation: the one default learner without learning.once_per_target (false), the rule before:
# the explorer may take a skill again from one state on the same target object in one episode
# (pick a wrong object, drop it, pick it again); the default takes another skill while one is left
# (configs/learner.yaml). Measured in docs/exploration.md, "Once per target".
# The paper's foraging task (section 4): reward 1 when an object is picked up; the episode ends
# when an object is held; the gripper is empty at the start; the foraging world guarantees that
# `find` succeeds. Mirrors afford.tasks.TaskConfig.
name: forage-retry            # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | action (any action; action_name restricts it)
    reward: 1.0                # reward for grasping any object (filters color/shape/size_min/size_max: none)

terminate_when: {}             # the episode ends when an object matching this filter is held ({} = any object)
gamma: 0.9                     # discount rate of eq. 9; paper silent: 0.9 makes one extra action cost 10% of the reward
max_actions: 20                # actions per episode before truncation (learning and evaluation)
start_holding: false           # the gripper is empty at the start (paper, section 4, assumption i)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:                      # the one default learner (configs/learner.yaml) with the one key below changed
  experiences: 300             # task experiences per run
  once_per_target: false       # the ablation: a skill may be taken again on the same object in one episode, the rule before
