# A goal heading that needs a turn just before the goal. The shortest path through the
# grid points alone arrives backwards and turns back in the last cell (a cusp between
# two grid points, where |c| stays small), which no pusher can follow.
slider: {beta: uniform, length: 0.3004, width: 0.4929}
pusher: {max_speed: 14.1947, max_turn_rate: 3.7973, radius: 0.0626}
start: {x: 3.0, y: 12.3889}
goal: {heading: 0.501, x: 9.0365, y: 10.4566}
workspace: {xmax: 12.0365, xmin: 0.0, ymax: 15.4755, ymin: 0.0}
clearance: 0.0658
obstacles:
  - [[2.3679, 3.4542], [1.7484, 3.7157], [1.6504, 3.8903], [1.8954, 4.4637], [2.5927, 4.5373], [2.6873, 3.7717]]
  - [[6.5607, 2.7343], [6.3262, 1.4718], [6.6767, 1.4067], [6.8461, 2.3187], [7.758, 2.1493], [7.8231, 2.4998]]
  - [[8.2017, 13.0738], [7.8511, 13.1463], [7.4464, 13.5413], [8.5155, 14.1097], [8.6464, 13.3248], [8.6591, 13.1761]]
  - [[7.8381, 8.3997], [6.9493, 7.6383], [7.27, 7.264], [7.7844, 7.7047], [8.2252, 7.1903], [8.5995, 7.511]]
  - [[5.0739, 5.1823], [4.5639, 6.4436], [4.7198, 6.8077], [6.4591, 5.9515], [6.4465, 5.918], [5.9266, 5.3564]]
  - [[9.1104, 3.7772], [8.1663, 3.999], [7.8303, 4.5048], [9.1204, 5.0107], [9.2403, 4.3272]]
