# A U-turn around the end of a long wall: up past the wall, over it, and down the other
# side, arriving upside down (heading pi) beside the start.
slider: {width: 0.7, length: 0.5, beta: limit_surface}
pusher: {radius: 0.1, max_speed: 2.0, max_turn_rate: 2.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {x: 3.0, y: 0.0, heading: 3.141592653589793}
clearance: 0.05
obstacles:
  - [[1.2, -4.0], [1.8, -4.0], [1.8, 4.0], [1.2, 4.0]]
