# Labelled husky instructions that name an obstacle and hedge the amount ("about", "roughly",
# "around", "or so", "approximately", "some", "~", "give or take", "-ish", "more or less"):
# a hedge never changes the amount, and naming the obstacle never adds to it. steps:
# [[action, amount], ...] in metres and degrees. reject: true (with steps: []) where the amount
# is a range ("a metre or two"): which end is meant would be a guess.
#
# "drive through the cloth, about 2 m more": the person said no other distance for the drive,
# so the 2 m is how far it goes (it used to come out 3 m: the 1 m default of "drive through the
# cloth" plus the 2 m). After a drive with a distance said, "2 m more" still adds.
action_set: husky
cases:
  - text: drive through the cloth about 2 m
    steps: [[forward, 2]]
  - text: go forward roughly 2 metres past the crate
    steps: [[forward, 2]]
  - text: about 2 m or so through the curtain
    steps: [[forward, 2]]
  - text: push through the cloth for 2 m or so
    steps: [[forward, 2]]
  - text: go around 2 m forward
    steps: [[forward, 2]]
  - text: go forward approximately 1.5 m through the curtain
    steps: [[forward, 1.5]]
  - text: drive through the table cloth for some 2 metres
    steps: [[forward, 2]]
  - text: go straight ~2 m past the box
    steps: [[forward, 2]]
  - text: go through the curtain 2 m give or take
    steps: [[forward, 2]]
  - text: drive through the cloth more or less 2 m
    steps: [[forward, 2]]
  - text: go forward 2-ish metres through the curtain
    steps: [[forward, 2]]
  - text: push through the curtain around about 1 m
    steps: [[forward, 1]]
  - text: go past the crate approx 3 m
    steps: [[forward, 3]]
  - text: drive about 2 m past the tree then turn around
    steps: [[forward, 2], [turn_left, 180]]
  - text: turn right roughly 20 degrees and go through the cloth about 2 m
    steps: [[turn_right, 20], [forward, 2]]
  - text: drive through the cloth, about 2 m more
    steps: [[forward, 2]]
  - text: push through the curtain, 2 m or so more
    steps: [[forward, 2]]
  - text: go through the curtain, roughly another 2 m
    steps: [[forward, 2]]
  - text: go forward 1 m, then about 2 m more through the cloth
    steps: [[forward, 1], [forward, 2]]
  - text: drive forward roughly 2 m right through the cloth
    steps: [[forward, 2]]
  - text: go forward a metre or two through the curtain
    reject: true
    steps: []
  - text: drive 1 or 2 m through the cloth
    reject: true
    steps: []
