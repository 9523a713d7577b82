name: office
description: Indoor sites (a corridor, a room, two rooms and a doorway) with furniture and pillars along the walls; nothing new in the way. The seed picks the layout.
time_limit_s: 120
goal_tolerance: 0.5
lidar: {beams: 720, fov_deg: 360, range_min: 0.1, range_max: 30.0, height: 0.5, rate_hz: 10, noise_std: 0.01}
site: {family: office, blocked: false}
