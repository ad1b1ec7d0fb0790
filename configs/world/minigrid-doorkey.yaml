# Minigrid's DoorKey (Farama minigrid, `pip install 'afford[minigrid]'`): a key, a locked door of
# the key's colour in a wall that splits the grid, and the goal square behind it. Minigrid's own
# reward (1 - 0.9 * steps / max_steps) comes when the agent steps onto the goal, which ends the
# episode. Mirrors afford.worlds.minigrid.config.MinigridConfig; episode rules (max_actions,
# start_holding: false) are the task's: configs/tasks/minigrid-explore.yaml, minigrid-doorkey.yaml.
kind: minigrid                 # world kind (afford.worlds registry)
name: minigrid-doorkey         # label written into run folders and logs
env: MiniGrid-DoorKey-8x8-v0   # Gymnasium id of the Minigrid environment (5x5, 6x6, 8x8, 16x16 exist)
options: {}                    # keyword options of gymnasium.make(env, ...), e.g. {max_steps: 640, agent_view_size: 7}; {} = Minigrid's defaults (8x8: max_steps 640, 7x7 view)

skills:
  find_turn: left              # find turns in place this way (left | right), one primitive turn at a time, at most 4
  goto_timeout: 40             # goto gives up after this many primitive steps; an 8x8 grid needs at most ~20
