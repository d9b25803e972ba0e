# A wide, short slider whose start and goal headings both point across the route. From
# the initial guess whose heading leads and turn-around arcs follow its small turning
# radius, step 1 ends locally infeasible (on a knife edge: rounding the numbers to four
# digits lets it succeed); from leads and arcs twice as long it succeeds.
slider: {beta: limit_surface, length: 0.320283, width: 1.171351}
pusher: {max_speed: 11.116065, max_turn_rate: 2.59335, radius: 0.189095}
start: {heading: 0.249135, x: 3.0, y: 9.212611}
goal: {heading: -0.16229, x: 18.795819, y: 6.679359}
workspace: {xmax: 21.795819, xmin: 0.0, ymax: 16.241166, ymin: 0.0}
clearance: 0.060735
obstacles:
  - [[12.2567, 3.7269], [13.6501, 4.3142], [13.4314, 4.8333], [12.557, 4.4648], [12.1884, 5.3392], [11.6694, 5.1204]]
  - [[11.3915, 8.9468], [10.5757, 9.1217], [10.3673, 9.4374], [10.2289, 9.9924], [10.385, 10.5004], [11.3349, 10.7639]]
  - [[16.4759, 10.5364], [15.1081, 11.104], [15.3584, 11.3465], [16.7626, 10.9662], [16.9347, 10.689]]
  - [[4.5544, 4.1993], [4.2405, 4.6431], [4.682, 5.3648], [5.4667, 5.2964], [5.8183, 4.4554]]
  - [[6.7738, 11.2418], [5.9099, 11.4577], [6.2258, 12.5658], [6.9064, 12.424], [7.1107, 11.7734]]
  - [[8.7693, 3.8136], [8.0333, 3.4277], [8.2784, 2.9601], [8.5469, 3.1008], [8.6877, 2.8324], [9.1552, 3.0775]]
  - [[12.9424, 12.6843], [13.5875, 13.3733], [13.364, 13.5826], [12.9282, 13.117], [12.4626, 13.5528], [12.2534, 13.3294]]
