# A box turned by 90 degrees where it stands: one face cannot do it, two faces can.
slider: {polygon: [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]], beta: uniform}
pusher: {radius: 0.2, max_speed: 2.0, max_turn_rate: 3.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {heading: 1.5707963267948966}
clearance: 0.01
