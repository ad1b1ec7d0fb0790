# Ablation: the one default learner with the greedy policy's memory of the release before
# (greedy.memory: episode: a return to a state counts as a stay of one step, no near rule); the
# default is loops (configs/learner.yaml). Only the greedy policy that evaluation runs differs:
# training is the same, experience for experience. Measured against the default in
# docs/exploration.md, "Memory within an episode" (DoorKey is where the two differ most).
# Minigrid's DoorKey as an afford task: pick up the key, unlock the door of its colour, go
# through, step onto the goal. The reward is Minigrid's own (1 - 0.9 * steps / max_steps when the
# agent reaches the goal, which ends the episode), so the agent learns the whole chain from a
# single sparse reward. Mirrors afford.tasks.TaskConfig; max_actions counts skill executions.
name: minigrid-doorkey-episode # label written into run folders

rewards:                       # ordered reward rules, first match wins; no match = reward 0
  - event: world               # Minigrid's own reward (only reaching the goal pays)
    reward: 1.0                # times 1: the task pays what Minigrid pays

terminate_when: null           # holding never ends an episode; Minigrid ends it on the goal (or at max_steps)
gamma: 0.9                     # discount rate per skill execution (eq. 9): the ~8-skill solution keeps 0.9^8 = 43% of the reward
max_actions: 30                # skill executions per episode before truncation (a solution takes 6-12)
start_holding: false           # Minigrid starts empty-handed (required by the minigrid world)

evaluation:                    # Figure 4: greedy policy on fixed episodes that are never learned from
  every: 25                    # evaluate after every this many task experiences (25: 40 points over 1000; the evaluation dominates the run time)
  episodes: 30                 # evaluation episodes (fixed layouts) per evaluation
  seed: 1000000                # base seed of the evaluation layouts (distinct from training seeds)

learning:                      # the one default learner (configs/learner.yaml) with the one key below changed
  experiences: 1000            # task experiences per run; measured with the one default learner (12 seeds, 30 layouts): greedy success 0.903 at 1000, 10 of 12 seeds >= 90%, first >= 90% at a median of 525 (docs/minigrid.md, "One learner")
  greedy:
    memory: episode            # the ablation: the rule before (a return is a one-step stay)
