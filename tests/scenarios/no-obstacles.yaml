# No obstacles at all, a workspace and acceleration limits: step 1 has no obstacle pieces
# to keep clear of, only the workspace's sides.
slider: {width: 1.2967272574118118, length: 1.2840433229630777, beta: limit_surface}
pusher: {radius: 0.2024383242762661, max_speed: 4.547793476996123, max_turn_rate: 5.36665980708379,
  max_accel: 12.094266713328542, max_angular_accel: 7.936346895864872}
start: {x: 3.0, y: 4.903918859605899}
goal: {x: 10.868558164184309, y: 7.280676061782539}
clearance: 0.051330287052876726
workspace: {xmin: 0.0, xmax: 13.868558164184309, ymin: 0.0, ymax: 12.17029685552624}
obstacles: []

