# Two homotopy classes. Found by a sweep of random scenarios (kept at full precision) when,
# on the shorter class, |c| peaked 1.2% over its bound between grid points and the
# repair's step 1 (finer grid, contact margin) ended locally infeasible, while the longer
# class planned. The planner's own guess now plans the shorter class without a repair;
# from the tightest guess (TIGHT in tests/test_planner.py) the shorter class's step 1
# fails and the longer class plans.
slider: {beta: limit_surface, length: 0.46876500441156493, width: 0.8842359614742468}
pusher: {max_accel: 3.5676293470719544, max_angular_accel: 15.272963149627298, max_speed: 3.218897094846305, max_turn_rate: 3.422356953577033, radius: 0.15479810318245557}
start: {heading: 0.9417698986615164, x: 3.0, y: 4.238514815554444}
goal: {x: 11.533253075042083, y: 3.368640846822348}
workspace: {xmax: 14.533253075042083, xmin: 0.0, ymax: 12.495726435760965, ymin: 0.0}
clearance: 0.010390764680194531
obstacles:
  - [[6.8548, 5.7228], [6.1404, 6.4498], [6.6349, 7.7311], [6.8446, 7.8551], [8.5745, 7.038], [7.9506, 5.9055]]
  - [[11.1438, 9.1976], [11.6484, 10.1402], [11.1286, 10.4185], [10.9023, 9.9957], [10.4795, 10.222], [10.2012, 9.7022]]
  - [[2.7006, 8.5858], [2.657, 9.3367], [2.6595, 9.3953], [2.9728, 9.4424], [3.0267, 9.1994], [2.975, 8.6108]]
  - [[7.53, 3.1072], [6.5142, 3.3715], [6.7206, 3.5424], [7.1621, 3.6094]]
  - [[5.5557, 9.5609], [5.1633, 9.5671], [5.1496, 9.8239], [5.2912, 10.2189], [5.494, 10.2474], [5.5343, 10.0762]]
  - [[11.9692, 6.5944], [11.8122, 7.0201], [11.9388, 7.2756], [12.4245, 7.3463], [12.5004, 7.3023], [12.2225, 6.6265]]
