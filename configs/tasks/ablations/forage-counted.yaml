# Ablation: the one default learner without greedy.unchanged (false), the rule before: a skill
# that came back at once to the very observation it left counts only as one more return of the
# loops memory; the default makes it worth 0 while the episode sees that observation
# (configs/learner.yaml). Only the greedy policy that evaluation runs differs: training is the
# same, experience for experience. Measured in docs/exploration.md, "Unchanged observations".
# The paper's foraging task (section 4): reward 1 when an object is picked up; the episode ends
# when an object is held; the gripper is empty at the start; the foraging world guarantees that
# `find` succeeds. Mirrors afford.tasks.TaskConfig.
name: forage-counted          # label written into run folders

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
  greedy:
    unchanged: false           # the ablation: returns to an unchanged observation are only counted, the rule before
