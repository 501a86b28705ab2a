# Goal-distance tasks on the Ant Maze (SNAP paper, section 4, Table 1: goals 20/40/60/80 steps away;
# one step = 1 m here). All start at the bottom-left free map cell. The goal of task Dnn is the
# corridor cell whose shortest length (A* then any-angle smoothing, on 1 m cells) is closest to nn m.
# Time limits: about 3x the task's A* length at the agent's 1 m/s, rounded up to 10 s.
# Frozen with the foundation issue: do not move starts or goals to improve a result.
defaults:
  start: start
  goal_radius: 1.0
  kind: distance
tasks:
  - {id: D20, goal: goal20, time_limit: 70, description: "goal 20 m of shortest path from the start"}
  - {id: D40, goal: goal40, time_limit: 120, description: "goal 40 m of shortest path from the start"}
  - {id: D60, goal: goal60, time_limit: 190, description: "goal 60 m of shortest path from the start"}
  - {id: D80, goal: goal80, time_limit: 250, description: "goal 80 m of shortest path from the start"}
