# Behavioural-study tasks on the Far East Plaza STAND-IN plan (SNAP paper, section 5, Table 2).
# The layout file is the *training* layout: west_door and south_door open, shortcut_door closed.
# S1 is the west concourse (main mall at the west corridor), S2 the south entrance, S5 the
# north-east entrance. Time limits: about 3x the task's test-time A* length at the agent's 1 m/s,
# rounded up to 10 s. Frozen with the foundation issue: do not move starts, goals or doors to
# improve a result.
defaults:
  goal: goal
  goal_radius: 1.0
tasks:
  - {id: T1, kind: shortest, start: S1, time_limit: 110,
     description: "shortest path from S1 to the goal"}
  - {id: T2, kind: shortest, start: S2, time_limit: 120,
     description: "shortest path from S2 to the goal"}
  - {id: T3, kind: detour, start: S1, doors_closed: [west_door], time_limit: 170,
     description: "from S1 with the goal room's west door blocked (detour)"}
  - {id: T4, kind: detour, start: S2, doors_closed: [west_door], time_limit: 150,
     description: "from S2 with the goal room's west door blocked (detour)"}
  - {id: T5, kind: shortcut, start: S5, doors_opened: [shortcut_door], time_limit: 50,
     description: "from S5 with the normally closed east door opened (shortcut)"}
