"""Policy learning over internal states (paper, section 3).

- :mod:`afford.policy.model` — the task model estimated from experiences (eq. 10-12);
- :mod:`afford.policy.value_iteration` — value iteration and the greedy policy (eq. 8-9);
- :mod:`afford.policy.splitting` — value- and reinforcement-interval bipartitions (eq. 13-14);
- :mod:`afford.policy.states` — state representations (expert, discretized, acquired hook).
"""
