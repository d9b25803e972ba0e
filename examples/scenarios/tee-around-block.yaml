# A T-shaped slider, the Push-T block at 1/200 scale: a bar and a stem, with the centre of
# its limit surface and beta given (the centre of gravity lies on the stem, off the area
# centroid). The poses are the body origin's: the middle of the bar's outer edge.
slider:
  parts:
    - [[-0.3, 0.0], [0.3, 0.0], [0.3, 0.15], [-0.3, 0.15]]
    - [[-0.075, 0.15], [0.075, 0.15], [0.075, 0.6], [-0.075, 0.6]]
  center: [0.0, 0.225]
  beta: 0.27386
pusher: {radius: 0.075, max_speed: 1.0, max_turn_rate: 3.0, max_accel: 2.0}
start: {x: 0.0, y: 0.0, heading: 0.0}
goal: {x: 3.0, y: 2.5, heading: 1.5707963}
obstacles:
  - [[1.0, 0.9], [2.0, 0.9], [2.0, 1.4], [1.0, 1.4]]
workspace: {xmin: -1.5, xmax: 4.5, ymin: -1.5, ymax: 4.0}
