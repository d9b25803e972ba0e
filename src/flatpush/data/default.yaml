# The built-in scenario of `flatpush demo`, after the paper's experiment: a = b = 1 m,
# r = 0.2 m, |v_p| < 20 m/s, |omega_p| < 5 rad/s, from (0, 0) to (8, 8), headings free.
# Four polygons, two of them non-convex (an L and a notched block); the L and the
# triangle block the straight line. Every gap between polygons is >= 2.0 m, and the free
# space eroded by 1.0 m (more than the 0.9 m reach of slider plus pusher from the
# slider's centre, in any orientation) still joins start and goal. The 1 x 1 slider
# squares at start and goal are >= 0.53 m from every polygon.
slider: {width: 1.0, length: 1.0, beta: uniform}
pusher: {radius: 0.2, max_speed: 20.0, max_turn_rate: 5.0}
start: {x: 0.0, y: 0.0}
goal: {x: 8.0, y: 8.0}
clearance: 0.01
workspace: {xmin: -2.0, xmax: 10.0, ymin: -2.0, ymax: 10.0}
obstacles:
  # L-shape (non-convex) across the diagonal
  - [[2.2, 2.4], [4.8, 2.4], [4.8, 5.0], [3.8, 5.0], [3.8, 3.4], [2.2, 3.4]]
  # triangle across the diagonal, in front of the goal
  - [[5.4, 7.2], [7.6, 5.2], [7.0, 7.3]]
  # pentagon (convex), upper left
  - [[-1.2, 5.6], [0.6, 5.2], [1.4, 6.8], [0.2, 8.0], [-1.4, 7.2]]
  # notched block (non-convex), lower right
  - [[6.8, 0.2], [9.0, 0.6], [8.8, 2.6], [7.9, 1.6], [7.0, 2.2]]
