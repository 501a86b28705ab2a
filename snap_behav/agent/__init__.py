"""The SNAP agent (paper 3-5): environment, PPO controller, adaptive planner, rollouts.

- :mod:`.world`: batched motion / collision / observation (shared by everything below);
- :mod:`.env`: the gymnasium environment (registered ids ``SnapBehav/Nav-*-v0``);
- :mod:`.vecenv`: the batched SB3 vector environment used for training;
- :mod:`.policy`: the controller at run time (pickle-free weights, batched numpy actor, frames);
- :mod:`.training`: the controller's training (BC, DAgger, PPO);
- :mod:`.teacher`: the imitation teacher's labels on wall variants (sensed changes only);
- :mod:`.planner`: adaptive navigation (vector / topological, RPE, edge removal, fallback);
- :mod:`.route`: the controller's aim on a topological leg (the remembered route, in sight);
- :mod:`.navigator`: batched rollouts of many agents on one task;
- :mod:`.simulate`: the optimal SR/ARR agent of the behavioural study (``simulate_agents``);
- :mod:`.incremental`: Algorithm 1 (incremental learning);
- :mod:`.evaluate`: controller success on local targets and baselines.
"""
