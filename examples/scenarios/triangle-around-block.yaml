# A triangle brought around a block to a given pose.
slider: {polygon: [[-0.5, -0.2887], [0.5, -0.2887], [0.0, 0.5774]], beta: uniform}
pusher: {radius: 0.2, max_speed: 2.0, max_turn_rate: 3.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {x: 0.0, y: 5.0, heading: 1.5707963267948966}
clearance: 0.01
obstacles:
  - [[-1.0, 2.0], [1.0, 2.0], [1.0, 3.0], [-1.0, 3.0]]
