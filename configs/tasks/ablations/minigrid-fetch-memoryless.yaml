# Ablation: the one default learner with the memoryless greedy policy of eq. 8 (greedy.memory:
# none), the rule before; the default is loops (configs/learner.yaml). Only the greedy policy
# that evaluation runs differs: training is the same, experience for experience. Measured against
# the default in docs/exploration.md, "Memory within an episode".
# Fetch a ball in Minigrid's Fetch world: +1 for picking up a ball, 0 for a key. Every pickup
# ends the episode (Minigrid's Fetch rule), so a wrong pick costs the whole episode. The object is
# named here, in the task file (a filter on type; add `color: ...` for a colour), not in Minigrid's
# mission string, which the agent does not read. The learned vocabulary says whether pick will
# succeed, not whether the object is a ball: the acquired representation must split the
# "pickable object in front" state by pick on type(x) (eq. 14). Mirrors afford.tasks.TaskConfig.
name: minigrid-fetch-memoryless # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: picked              # picked | dropped | toggled | action | world (see afford.tasks)
    type: ball                 # only picking up a ball matches this rule (filters: type, color, state)
    reward: 1.0                # reward for fetching a ball

terminate_when: {}             # the episode ends when any object is held (Minigrid's Fetch ends it there too)
gamma: 0.9                     # discount rate per skill execution (eq. 9)
max_actions: 20                # skill executions per episode before truncation
start_holding: false           # Minigrid starts empty-handed (required by the minigrid world)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 10                    # evaluate after every this many task experiences
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:                      # the one default learner (configs/learner.yaml) with the one key below changed
  experiences: 300             # task experiences per run; with the one default learner (pooled reward splits) 9 of 16 seeds end at 0.82-0.91 success, the rest without the ball split (docs/minigrid.md, "One learner")
  greedy:
    memory: none               # the ablation: the memoryless greedy policy, the rule before
