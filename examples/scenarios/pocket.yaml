# A box pushed into a U-shaped pocket open towards the start, to end headed out of its
# mouth (heading pi/2: pushing towards -x): it must turn around inside. One non-convex
# obstacle around the goal. The default step 1 (SCP) fails on the route in; IPOPT's
# solves it. With the contact margin `flatpush execute` keeps for feedback by default
# (45% of the contact range), the box turns too wide to turn around inside: execute
# plans again with a smaller one.
slider: {width: 0.6, length: 0.6, beta: uniform}
pusher: {radius: 0.1, max_speed: 3.0, max_turn_rate: 4.0}
start: {x: -3.0, y: 0.0}
goal: {x: 2.0, y: 0.0, heading: 1.5707963267948966}
clearance: 0.02
obstacles:
  - [[1.0, -1.3], [3.4, -1.3], [3.4, 1.3], [1.0, 1.3], [1.0, 0.9], [3.0, 0.9], [3.0, -0.9], [1.0, -0.9]]
