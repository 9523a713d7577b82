# Labelled grid instructions that say a sequence the way people do: alternation and
# interleaving, "each", "respectively", misspellings of those words, "as many times as ...",
# "the same again" and other back-references (config/actions/grid.yaml). steps: [[action,
# cells]]; consecutive moves in the same direction are one step, as in instructions_grid.yaml.
# reject: true (with steps: []) where the counts do not say which move gets which: the parser
# must refuse, never guess.
#
# How the counts are read where they could be read more than one way:
# - "alternately N times" (also "N times each" after it) is N rounds of the moves in turn.
# - "N times each" without alternation gives every move N, in the order said.
# - "respectively" pairs the amounts with the moves in the order said; a bare number takes the
#   unit said after it ("2 and 3 times"). Another number of amounts than moves is refused.
# - "the same again" / "do it again" / "repeat that" repeats the clause before it; a list said
#   with commas only ("up, right, then the same again") counts as one clause.
# - "as many times as the first move" counts the first move said; "as many times as before" the
#   one just before; "as many times as you went up" every move up so far.
# - "right the same" after a move is the same number of cells; "then the same" alone repeats.
# - "once more" / "one more time" / "twice more" after a move said with a count ("left three
#   times") adds to the count (left 4); after a distance ("up 3") or several moves it repeats
#   the clause, as "again" and "do it again" always do.
action_set: grid
cases:
  # Alternation and interleaving.
  - text: go up and right alternately 3 times
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  - text: go up and right alternately 3 times each
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  - text: go up and right alternately four times each, then go left the same number of times that you went up
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1],
            [left, 4]]
  - text: alternate up and right four times each, then left the same number of times as up
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1],
            [left, 4]]
  - text: move up and right alternately four times apiece and then left the same number of times you moved up
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1],
            [left, 4]]
  - text: go up and right in turn four times each, then go left as many times as you went up
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1],
            [left, 4]]
  - text: go left and down in turns, 2 times
    steps: [[left, 1], [down, 1], [left, 1], [down, 1]]
  - text: up and right taking turns three times
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  - text: alternating between left and up twice
    steps: [[left, 1], [up, 1], [left, 1], [up, 1]]
  # "alternating" in a clause of its own is about the moves said before it.
  - text: go up then right, alternating, 3 times
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  - text: go down and right, 2 times each, alternating
    steps: [[down, 1], [right, 1], [down, 1], [right, 1]]
  - text: go up 2 and right 1 alternately 3 times
    steps: [[up, 2], [right, 1], [up, 2], [right, 1], [up, 2], [right, 1]]
  # A list said with commas alternates as a whole.
  - text: go up, left and down alternately twice
    steps: [[up, 1], [left, 1], [down, 1], [up, 1], [left, 1], [down, 1]]
  - text: go up and right alternately x3, then down as many times as you went right
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [down, 3]]
  # Each.
  - text: go left and up twice each
    steps: [[left, 2], [up, 2]]
  - text: move down and left three squares apiece
    steps: [[down, 3], [left, 3]]
  - text: go left, up and right twice each
    steps: [[left, 2], [up, 2], [right, 2]]
  - text: go up twice, then left and down 3 times each
    steps: [[up, 2], [left, 3], [down, 3]]
  # Respectively.
  - text: go left and up 2 and 3 times respectively
    steps: [[left, 2], [up, 3]]
  - text: go left 2 and up 3 respectively
    steps: [[left, 2], [up, 3]]
  - text: move right and down, 1 and 4 squares respectively
    steps: [[right, 1], [down, 4]]
  - text: go left and down respectively once and twice
    steps: [[left, 1], [down, 2]]
  - text: go left, up and right, 2, 3 and 4 times respectively
    steps: [[left, 2], [up, 3], [right, 4]]
  - text: go up and right three and one times respectively, then the same again
    steps: [[up, 3], [right, 1], [up, 3], [right, 1]]
  - text: go left then up, 2 and 3 times respectively
    steps: [[left, 2], [up, 3]]
  # Misspellings (read as the word and reported as corrections).
  - text: go up and right alternatly 3 times
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  - text: go up and right alternativly four times each
    steps: [[up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1], [up, 1], [right, 1]]
  # "alternatively" is a different word, but people type it for "alternately".
  - text: go down and left alternatively twice
    steps: [[down, 1], [left, 1], [down, 1], [left, 1]]
  - text: go up and left altenately 2 times
    steps: [[up, 1], [left, 1], [up, 1], [left, 1]]
  - text: go right and down alternetly twice each
    steps: [[right, 1], [down, 1], [right, 1], [down, 1]]
  - text: go right and up 2 and 3 times respectivly
    steps: [[right, 2], [up, 3]]
  - text: go left and down 3 and 1 times respectivelly
    steps: [[left, 3], [down, 1]]
  - text: go up and left 1 and 2 respecitvely
    steps: [[up, 1], [left, 2]]
  - text: go left and up twice eahc
    steps: [[left, 2], [up, 2]]
  # As many times as a back-reference.
  - text: go up 3 then go right as many times as you went up
    steps: [[up, 3], [right, 3]]
  - text: go up three times, then right as often as before
    steps: [[up, 3], [right, 3]]
  - text: go up 2, left 3, then down as many times as the first move
    steps: [[up, 2], [left, 3], [down, 2]]
  - text: go up 2, left 3, then down as many times as the last move
    steps: [[up, 2], [left, 3], [down, 3]]
  - text: go up 3 and right 2 and then down as many times as you went up
    steps: [[up, 3], [right, 2], [down, 3]]
  - text: go up 3, then right as many times as i said before
    steps: [[up, 3], [right, 3]]
  - text: go right 4 then go up the same number
    steps: [[right, 4], [up, 4]]
  # The same again, once more, do it again.
  - text: go up twice, then the same again
    steps: [[up, 4]]
  - text: go up twice, then same again
    steps: [[up, 4]]
  - text: go left twice and again
    steps: [[left, 4]]
  - text: go right 3 times, do it again
    steps: [[right, 6]]
  - text: go left thrice and once more
    steps: [[left, 4]]
  - text: go up 3 times, then one more time
    steps: [[up, 4]]
  - text: go right three times and twice more
    steps: [[right, 5]]
  - text: go up 3, then once more
    steps: [[up, 6]]
  # "repeat that twice" is two more times.
  - text: go down once, then repeat that twice
    steps: [[down, 3]]
  - text: go up, right, then the same again
    steps: [[up, 1], [right, 1], [up, 1], [right, 1]]
  - text: go up 2, right 1, the same again
    steps: [[up, 2], [right, 1], [up, 2], [right, 1]]
  - text: go left and up twice each, then repeat that
    steps: [[left, 2], [up, 2], [left, 2], [up, 2]]
  - text: go up 2 then do the same to the right
    steps: [[up, 2], [right, 2]]
  - text: go up 2 then right the same number of times then down the same again
    steps: [[up, 2], [right, 2], [down, 2]]
  - text: go right once, up twice, then repeat the whole thing
    steps: [[right, 1], [up, 2], [right, 1], [up, 2]]
  # Refused: the counts do not say which move gets which.
  - text: go left, up and right 2 and 3 times respectively
    reject: true
    steps: []
  - text: go left and up 2, 3 and 4 times respectively
    reject: true
    steps: []
  # One count with "respectively" may mean "each", or a count is missing: asked, not guessed.
  - text: go left and up 3 times respectively
    reject: true
    steps: []
  - text: go left 2 and up respectively
    reject: true
    steps: []
  - text: go up and right 2 and 3 times each
    reject: true
    steps: []
  - text: go up and right alternately 2 and 3 times
    reject: true
    steps: []
  - text: go up and right alternately 3 times respectively
    reject: true
    steps: []
  - text: go up 2 or 3 times
    reject: true
    steps: []
  - text: go right as many times as you went up
    reject: true
    steps: []
