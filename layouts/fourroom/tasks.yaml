# Four Room: one diagonal task across the rooms (subgoal-discovery demos and tests).
tasks:
  - {id: T1, kind: shortest, start: start, goal: goal, goal_radius: 1.0, time_limit: 60,
     description: "top-left room to bottom-right room"}
