"""Planning and explaining with the learned symbols (issue 24; docs/planning.md).

- :mod:`afford.planning.symbols`: conditions and split symbols of a run as propositions;
- :mod:`afford.planning.model`: the transitions a log shows over them;
- :mod:`afford.planning.export`: ``afford export-pddl`` (a PDDL domain, problems, PPDDL);
- :mod:`afford.planning.plan`: ``afford plan`` (Fast Downward through unified-planning,
  closed loop in the world, replanning);
- :mod:`afford.planning.explain`: ``afford explain`` (every rule and split traced to the
  experiences behind it).

The ``pddl``, ``unified-planning`` and ``up-fast-downward`` packages are the optional extra
``planning``; nothing here imports them before a command needs them.
"""
