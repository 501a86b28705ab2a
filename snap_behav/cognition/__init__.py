"""The SNAP agent's cognitive map (paper 3.1-3.5).

- :mod:`.sr`: transition matrices and the successor representation (Eq. 3-5);
- :mod:`.arr`: the approximate reward representation (Eq. 1-2);
- :mod:`.subgoals`: SR-entropy and SR-options subgoal discovery (3.4);
- :mod:`.topograph`: the subgoal graph and planner (3.5);
- :mod:`.cogmap`: :func:`build_cognitive_map`, the agent's one entry point;
- :mod:`.gridcells`, :mod:`.bvc`: grid cells (3.2) and boundary vector cells (agent room).
"""
