# Tabletop scale: a 9 cm block pushed by a 5 mm finger around a book on a 70 x 50 cm
# table, arriving face on at the far corner.
slider: {width: 0.09, length: 0.09, beta: limit_surface}
pusher: {radius: 0.005, max_speed: 0.2, max_turn_rate: 3.0}
start: {x: 0.1, y: 0.1, heading: -1.5707963267948966}
goal: {x: 0.6, y: 0.4, heading: 0.0}
clearance: 0.005
workspace: {xmin: 0.0, xmax: 0.7, ymin: 0.0, ymax: 0.5}
obstacles:
  - [[0.28, 0.12], [0.42, 0.12], [0.42, 0.34], [0.28, 0.34]]
