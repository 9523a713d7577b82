# Labelled instructions that talk about the scene, for the husky action set: descriptions and
# reassurance are context, never a command (issue 16, part 1). steps: [[action, amount], ...];
# reject: true where nothing may move (a negation, a description with no instruction, a
# reference with no amount and no view).
action_set: husky
cases:
  - text: it is just a cloth, keep going forward for 2 meters
    steps: [[forward, 2]]
  - text: that's only a curtain, drive forward 3 m
    steps: [[forward, 3]]
  - text: the crate is fine, turn right 20 degrees then go 1 meter
    steps: [[turn_right, 20], [forward, 1]]
  - text: Do not worry, it is soft. Go straight ahead 2.5 metres.
    steps: [[forward, 2.5]]
  - text: don't worry about it, turn left 30 degrees
    steps: [[turn_left, 30]]
  - text: the box is fine, go forward 2 m
    steps: [[forward, 2]]
  - text: it's only a curtain; push through it for 2 m
    steps: [[forward, 2]]
  - text: no worries, go forward 1 m
    steps: [[forward, 1]]
  - text: it is soft. go forward 2 meters
    steps: [[forward, 2]]
  - text: that is just a table cloth, drive forward 1.5 m
    steps: [[forward, 1.5]]
  - text: It's fine. Turn right 45 degrees.
    steps: [[turn_right, 45]]
  - text: this is only a plastic sheet, go straight 2 m
    steps: [[forward, 2]]
  - text: the curtain is harmless, go forward 3 metres
    steps: [[forward, 3]]
  - text: relax, it is only a cloth. forward 2 m
    steps: [[forward, 2]]
  - text: it is nothing, go forward 1 meter
    steps: [[forward, 1]]
  - text: that's a soft wall, drive forward 2 m
    steps: [[forward, 2]]
  - text: the tree is solid, turn left 45 degrees and go forward 2 m
    steps: [[turn_left, 45], [forward, 2]]
  - text: it's okay, turn right 10 degrees, then go forward 2 m
    steps: [[turn_right, 10], [forward, 2]]
  - text: rotate 17 degrees to the left, then it's just a table cloth, drive through it for 3 m
    steps: [[turn_left, 17], [forward, 3]]
  - text: the shelf is fine, back up 1 m
    steps: [[backward, 1]]
  - text: don't go forward
    reject: true
  - text: do not drive through the cloth
    reject: true
  - text: it is just a cloth
    reject: true
  - text: don't worry, it is soft
    reject: true
  - text: the crate is fine
    reject: true
  # References with no amount and no view (the node without a cost map, translate without
  # --scene): never a default distance, the answer asks how far (issue 16, part 2).
  - text: drive through the cloth
    reject: true
  - text: it's only a curtain, push through it
    reject: true
  - text: go around the tree on the left
    reject: true
  - text: pass it on the right
    reject: true
  - text: go past the crate
    reject: true
  - text: head towards the door
    reject: true
  - text: keep going until you are past the table
    reject: true
  - text: don't go around the tree
    reject: true
  # With an amount, the person's distance stands.
  - text: drive through the cloth for 2 m
    steps: [[forward, 2]]
  - text: go straight through the curtain, about 3 meters
    steps: [[forward, 3]]
