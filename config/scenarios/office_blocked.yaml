name: office_blocked
description: The office sites of the same seed with something new across the way (crates in a corridor or a room, a cloth hung across a doorway, a box in a doorway).
time_limit_s: 120
goal_tolerance: 0.5
lidar: {beams: 720, fov_deg: 360, range_min: 0.1, range_max: 30.0, height: 0.5, rate_hz: 10, noise_std: 0.01}
site: {family: office, blocked: true}
