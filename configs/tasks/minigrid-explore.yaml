# Exploration in a Minigrid world for `afford simulate` (paper 3.1): random skills, long
# episodes. Like configs/tasks/forage-explore.yaml but never starting with an object held (Minigrid's
# reset is always empty-handed; the minigrid world rejects start_holding). Mirrors
# afford.tasks.TaskConfig.
name: minigrid-explore         # label written into run folders

rewards:                       # logged with each experience; exploration ignores them
  - event: world               # Minigrid's own reward (reaching the goal; Fetch: the mission's object)
    reward: 1.0                # times 1: the logs show what Minigrid pays

terminate_when: null           # never end on holding; the episode ends when Minigrid ends it (goal, Fetch's pickup, max_steps)
max_actions: 40                # skill executions per exploration episode before truncation
start_holding: false           # Minigrid starts empty-handed (required by the minigrid world)
gamma: 0.9                     # unused by simulate; kept so that the file is a complete task
