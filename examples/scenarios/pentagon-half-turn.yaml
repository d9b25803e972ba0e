# A regular pentagon turned by 180 degrees in place.
slider:
  polygon: [[-0.2939, -0.4045], [0.2939, -0.4045], [0.4755, 0.1545], [0.0, 0.5], [-0.4755, 0.1545]]
  beta: uniform
pusher: {radius: 0.2, max_speed: 2.0, max_turn_rate: 3.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {heading: 3.141592653589793}
clearance: 0.01
