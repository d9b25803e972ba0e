# Sweep seed 406, at full precision (rounded, the path moves). A start heading that points
# away from the goal: the shortest path through the grid points alone turns by 80 degrees
# inside its first cell, where |c| peaks at 9.1 against a bound of 0.19 while it stays
# within the bound at the points; the repair from there ended locally infeasible.
slider: {beta: uniform, length: 0.39398590832573693, width: 0.38817217503236057}
pusher: {max_speed: 5.9444419703335445, max_turn_rate: 2.826708167824949, radius: 0.2291369358325273}
start: {heading: 0.9618859619221036, x: 3.0, y: 21.979512503974817}
goal: {x: 26.768593934716883, y: 20.10138701729571}
workspace: {xmax: 29.768593934716883, xmin: 0.0, ymax: 25.052658067088412, ymin: 0.0}
clearance: 0.04558976387577254
obstacles:
  - [[18.8708, 9.3025], [18.6038, 9.4932], [18.4327, 9.6417], [18.3711, 10.7162], [19.1564, 11.4531], [20.0664, 11.1597], [20.0649, 10.7044]]
  - [[23.2866, 23.4075], [23.0319, 21.8067], [23.47, 21.737], [23.655, 22.8998], [24.8178, 22.7147], [24.8875, 23.1528]]
  - [[8.7537, 16.6019], [8.6597, 16.8526], [8.4745, 18.0171], [9.8163, 16.9211], [9.5744, 16.8158]]
  - [[5.6879, 4.9776], [5.5721, 5.0904], [5.5124, 5.4436], [6.2064, 5.905], [6.5356, 5.5649], [6.3974, 5.3688]]
  - [[18.3506, 4.6877], [18.1821, 4.8927], [18.4472, 5.262], [18.6446, 5.2308], [18.8062, 5.1555], [18.9631, 4.9094]]
