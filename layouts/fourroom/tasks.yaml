# Four Room: one diagonal task across the rooms (subgoal-discovery demos and tests).
# Time limit: about 3x the A* length (15.2 m) at the agent's 1 m/s, rounded up to 10 s.
tasks:
  - {id: T1, kind: shortest, start: start, goal: goal, goal_radius: 1.0, time_limit: 50,
     description: "top-left room to bottom-right room"}
