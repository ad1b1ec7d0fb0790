# Fetch a ball in Minigrid's Fetch world: +1 for picking up a ball, 0 for a key. Every pickup
# ends the episode (Minigrid's Fetch rule), so a wrong pick costs the whole episode. The object is
# named here, in the task file (a filter on type; add `color: ...` for a colour), not in Minigrid's
# mission string, which the agent does not read. The learned vocabulary says whether pick will
# succeed, not whether the object is a ball: the acquired representation must split the
# "pickable object in front" state by pick on type(x) (eq. 14). Mirrors afford.tasks.TaskConfig.
name: minigrid-fetch           # label written into run folders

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

learning:                      # how the agent learns is the one default, configs/learner.yaml; a task sets only its budget
  experiences: 300             # task experiences per run; with the one default learner (pooled reward splits with evidence states) 14 of 16 seeds end at 0.88-0.91 success on 100 layouts, the rest without the ball split (docs/minigrid.md, "One learner")
