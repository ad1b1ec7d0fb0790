# Minigrid's Fetch (Farama minigrid, `pip install 'afford[minigrid]'`): three objects (keys and
# balls of random colours) in one room. Every pickup ends the episode (Minigrid's rule): with
# Minigrid's own reward when the object is the one the mission string names, with 0 otherwise.
# afford's tasks name the object in the task file instead (configs/tasks/minigrid-fetch.yaml).
# Mirrors afford.worlds.minigrid.config.MinigridConfig; episode rules are the task's.
kind: minigrid                 # world kind (afford.worlds registry)
name: minigrid-fetch           # label written into run folders and logs
env: MiniGrid-Fetch-8x8-N3-v0  # Gymnasium id of the Minigrid environment (also 5x5-N2, 6x6-N2)
options: {}                    # keyword options of gymnasium.make(env, ...); {} = Minigrid's defaults (8x8: max_steps 320, 7x7 view, sees through walls)

skills:
  find_turn: left              # find turns in place this way (left | right), one primitive turn at a time, at most 4
  goto_timeout: 40             # goto gives up after this many primitive steps; an 8x8 grid needs at most ~20
