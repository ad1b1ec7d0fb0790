# World-neutral exploration for `afford simulate` (paper 3.1: the agent acts to learn what its
# skills do, not to solve a task): what a world that ships no exploration task of its own runs
# (WorldKind.exploration_task; the foraging world's is tasks/forage-explore, Minigrid's
# tasks/minigrid-explore). Nothing in it names a world's events or object properties, so it fits
# every world. Mirrors afford.tasks.TaskConfig.
name: explore                  # label written into run folders

rewards: []                    # exploration logs no reward (a world's own exploration task may: event action | world)
terminate_when: null           # never end on holding; the episode ends when the world ends it, or at max_actions
max_actions: 30                # skill executions per exploration episode before truncation
start_holding: false           # every world can start empty-handed (a probability needs a world that can start holding)
gamma: 0.9                     # unused by simulate; kept so that the file is a complete task
