name: scenario3
description: A closed room; the only way to the goal is through the cloth and under the table,
  walls close every other way (the paper's scenario 3).
time_limit_s: 90
goal_tolerance: 0.5
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 12.0, y: 0.0}
lidar: {beams: 720, fov_deg: 360, range_min: 0.1, range_max: 30.0, height: 0.5, rate_hz: 10, noise_std: 0.01}
obstacles:
  - {name: crate, shape: box, x: 4.0, y: 1.6, yaw: 0.0, size: [1.0, 1.0, 1.0], kind: solid}
  - {name: table_cloth, shape: box, x: 8.0, y: 0.0, yaw: 0.0, size: [0.8, 4.0, 0.8], kind: pliable}
  - {name: wall_left, shape: wall, from: [8.0, 2.0], to: [8.0, 6.5], thickness: 0.3, height: 1.5, kind: solid}
  - {name: wall_right, shape: wall, from: [8.0, -2.0], to: [8.0, -6.5], thickness: 0.3, height: 1.5, kind: solid}
  # The room, out of the policy's 4 m local map along the way (its walls are 4.5 m and more
  # from start, goal and path).
  - {name: room_left, shape: wall, from: [-4.5, 6.5], to: [16.5, 6.5], thickness: 0.3, height: 1.5, kind: solid}
  - {name: room_right, shape: wall, from: [-4.5, -6.5], to: [16.5, -6.5], thickness: 0.3, height: 1.5, kind: solid}
  - {name: room_back, shape: wall, from: [-4.5, -6.5], to: [-4.5, 6.5], thickness: 0.3, height: 1.5, kind: solid}
  - {name: room_front, shape: wall, from: [16.5, -6.5], to: [16.5, 6.5], thickness: 0.3, height: 1.5, kind: solid}
randomize: {start_xy: 0.3, start_yaw_deg: 10, goal_xy: 0.3, obstacle_xy: 0.0}
