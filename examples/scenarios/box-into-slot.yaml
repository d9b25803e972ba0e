# A box pushed sideways into a slot between two walls, only 10 cm wider than the box.
slider: {width: 1.0, length: 1.0, beta: uniform}
pusher: {radius: 0.2, max_speed: 2.0, max_turn_rate: 3.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {x: 3.5, y: 0.0, heading: 0.0}
clearance: 0.01
obstacles:
  - [[2.2, 0.55], [5.0, 0.55], [5.0, 1.5], [2.2, 1.5]]
  - [[2.2, -1.5], [5.0, -1.5], [5.0, -0.55], [2.2, -0.55]]
