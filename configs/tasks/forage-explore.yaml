# Exploration in the foraging world for `afford simulate` (paper 3.1: the agent acts to learn what
# its skills do, not to solve a task); the foraging world's own (WorldKind.exploration_task). A
# task like any other, so that every episode rule lives in a task file: long episodes that go on
# after a pick, and a quarter of them starting with an object held so that pick and drop while
# holding are explored too. Mirrors afford.tasks.TaskConfig. (It was tasks/explore, which is
# world-neutral now; the name stays, so that its logs are byte for byte what they were.)
name: explore                  # label written into run folders

rewards:                       # logged with each experience; exploration ignores them
  - event: picked              # picked | dropped | action | world (see afford.tasks)
    reward: 1.0                # the forage reward, so exploration logs show what forage would pay

terminate_when: null           # exploration keeps going after a pick (null: never terminate on holding)
max_actions: 30                # actions per exploration episode before it is truncated
start_holding: 0.25            # probability that an episode starts with an object already held (paper silent; so that pick/drop while holding are explored)
gamma: 0.9                     # unused by simulate; kept so that the file is a complete task
