# References said without an amount, grounded in the robot's own view (issue 16): the robot is
# placed at `pose` [x m, y m, yaw rad] in the seeded scenario world, scans, builds its cost map
# and grounds `text` in it (remove-nav translate --scene SCENE --seed SEED --pose X Y YAW).
# Checked geometrically against the scenario's ground truth, not by exact numbers:
#   expect: through -> one drive through; the whole chassis ends past the far side of the
#                      obstacle ahead (`target`).
#   expect: around  -> a detour on `side` (left / right, or any when absent): every pose keeps
#                      the chassis clear of every solid obstacle, ends past `target`'s far side,
#                      facing the original heading.
#   expect: beyond  -> straight on, clear of every solid obstacle, past `target`.
#   expect: refuse  -> rejected, with a question (nothing moves).
action_set: husky
cases:
  # scenario2's table cloth (x 7.6..8.4 across y -1..3; seeded jitter 0.2 m)
  - {scene: scenario2, seed: 0, pose: [5.8, 0.0, 0.0], text: drive through it, expect: through, target: table_cloth}
  - {scene: scenario2, seed: 1, pose: [6.0, 0.2, 0.05], text: "it's just a cloth, drive through it", expect: through, target: table_cloth}
  - {scene: scenario2, seed: 2, pose: [5.6, -0.2, -0.1], text: push through the table cloth, expect: through, target: table_cloth}
  - {scene: scenario2, seed: 3, pose: [6.2, 0.0, 0.1], text: go through the cloth, it is soft, expect: through, target: table_cloth}
  - {scene: scenario2, seed: 4, pose: [5.9, 0.3, 0.0], text: "don't worry, go straight through it", expect: through, target: table_cloth}
  - {scene: scenario2, seed: 5, pose: [5.9, 0.0, 0.0], text: the cloth is harmless. drive thru it, expect: through, target: table_cloth}
  - {scene: scenario3, seed: 0, pose: [6.0, 0.0, 0.0], text: drive through the curtain, expect: through, target: table_cloth}
  - {scene: scenario3, seed: 1, pose: [5.8, 0.1, -0.05], text: just push through it, expect: through, target: table_cloth}
  # the tree (radius 0.5 at x 7, y 0; jitter 0.2 m)
  - {scene: tree, seed: 0, pose: [5.2, 0.0, 0.0], text: go around the tree on the left, expect: around, side: left, target: tree}
  - {scene: tree, seed: 0, pose: [5.2, 0.0, 0.0], text: pass the tree on the right, expect: around, side: right, target: tree}
  - {scene: tree, seed: 1, pose: [5.0, 0.2, 0.1], text: go around it on the left side, expect: around, side: left, target: tree}
  - {scene: tree, seed: 2, pose: [5.4, -0.1, -0.05], text: pass it on the right, expect: around, side: right, target: tree}
  - {scene: tree, seed: 3, pose: [5.1, 0.0, 0.0], text: go past the tree, expect: around, target: tree}
  - {scene: tree, seed: 4, pose: [5.3, 0.1, 0.0], text: keep the tree on your left, expect: around, side: right, target: tree}
  - {scene: tree, seed: 5, pose: [5.2, -0.2, 0.0], text: "it's solid, go left around it", expect: around, side: left, target: tree}
  - {scene: tree, seed: 6, pose: [5.0, 0.0, 0.05], text: drive around the tree to the right, expect: around, side: right, target: tree}
  - {scene: tree, seed: 7, pose: [5.5, 0.0, 0.0], text: get past it on the left, expect: around, side: left, target: tree}
  - {scene: tree, seed: 8, pose: [5.2, 0.1, -0.1], text: "turn left 10 degrees, then pass the tree on the right", expect: around, side: right, target: tree}
  # beyond: straight on past something beside the way (scenario2's crates at x 4, |y| >= 0.7)
  - {scene: scenario2, seed: 0, pose: [2.4, 0.0, 0.0], text: keep going until you are past the crate, expect: beyond, target: crate_left}
  - {scene: scenario1, seed: 0, pose: [2.4, 0.0, 0.0], text: go straight until you're past the boxes, expect: beyond, target: crate_left}
  # refused: through a solid thing blocked behind, nothing in view, a place a cost map cannot know
  - {scene: tree, seed: 0, pose: [5.2, 0.0, 0.0], text: keep going until you are past the tree, expect: refuse}
  - {scene: tree, seed: 0, pose: [1.0, 0.0, 0.0], text: drive through it, expect: refuse}
  - {scene: tree, seed: 0, pose: [5.2, 0.0, 0.0], text: head towards the door, expect: refuse}
  - {scene: scenario2, seed: 0, pose: [5.8, 0.0, 0.0], text: go around the cloth on the left, expect: refuse}
  - {scene: tree, seed: 0, pose: [5.2, 0.0, 0.0], text: "don't go around the tree", expect: refuse}
