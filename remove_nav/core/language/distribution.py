"""
The parser's fourth stage: counts and amounts given to the moves of a clause as a person means.

"Each" gives every move the count, "alternately" / "in turn" repeats the moves in turn (the
count is the number of rounds), "respectively" pairs the amounts with the moves in order and is
refused when their numbers differ. Such a clause takes in the bare moves listed before it with
commas ("go left, up and right twice each"); a clause of modifiers only ("..., twice") goes to
the move before it.
"""

import dataclasses
from typing import List, Tuple

from remove_nav.core.language.parse_types import Amount, Clause, ParseError, plural, Segment


def join_clauses(clauses: List[Clause]) -> List[Clause]:
    """Join modifier-only clauses and the moves a distributing clause is about to their clause."""
    merged: List[Clause] = []
    for clause in _gather(clauses, respective=True):
        if merged and _modifier_only(clause):
            target = merged[-1]
            if clause.respective or target.respective:
                # "go left 2 and up, 3 times respectively": the amounts stay in order.
                target.segments += clause.segments
            else:
                last = target.segments[-1]
                for s in clause.segments:
                    _attach(last, s)
            target.each |= clause.each
            target.alternate |= clause.alternate
            target.respective |= clause.respective
            continue
        merged.append(clause)
    return _gather(merged, respective=False)


def _modifier_only(clause: Clause) -> bool:
    return all(not s.has_head and not s.cancel and not s.more
               and not (s.ref and s.ref[0] in ('repeat', 'repeat_all', 'same'))
               for s in clause.segments)


def _gather(clauses: List[Clause], respective: bool) -> List[Clause]:
    """
    Join to a clause that distributes amounts the clauses before it that it is about.

    Those are a list said with commas ("go left, up and right twice each"), or any bare moves
    when it has fewer than two of its own ("go up then right, alternately, 3 times").

    :param respective: the pass before modifier-only clauses are merged, for
        "respectively" only: the amounts said with commas ("2, 3 and 4 times
        respectively") are gathered in order too.
    """
    out: List[Clause] = []
    for clause in clauses:
        if respective and clause.respective:
            while out and clause.listed and (out[-1].bare or _modifier_only(out[-1])):
                _join(out.pop(), clause)
        elif not respective and clause.distributes:
            while out and out[-1].bare and (
                    clause.listed or sum(s.has_head for s in clause.segments) < 2):
                _join(out.pop(), clause)
        out.append(clause)
    return out


def _join(before: Clause, clause: Clause):
    """Put ``before``'s segments at the start of ``clause``."""
    clause.segments[:0] = before.segments
    clause.opener = before.opener
    clause.each |= before.each
    clause.alternate |= before.alternate
    clause.respective |= before.respective


def _attach(target: Segment, extra: Segment):
    """Give ``target`` the modifiers of a segment that has no move of its own."""
    if extra.amounts and target.amounts:
        raise ParseError(f'I found two amounts for {target.text!r}: '
                         f'{target.amounts[0].text!r} and {extra.amounts[0].text!r}.')
    if extra.counts and target.counts:
        raise ParseError(f'I found two counts for {target.text!r}.')
    target.amounts += extra.amounts
    target.counts += extra.counts
    target.small |= extra.small
    target.ref = target.ref or extra.ref
    target.dest = target.dest or extra.dest
    target.path = target.path or extra.path
    target.words += extra.words


def expand(clause: Clause, max_steps: int) -> List[List[Segment]]:
    """
    Order the segments of a clause as they are carried out, "each" and the like applied.

    :param max_steps: the action set's step limit; rounds of "alternately" making more than
        four times as many steps are refused before they are made.
    :return: the groups of segments in order (one group per round of "alternately").
    """
    segs = clause.segments
    if clause.respective:
        segs = _respectively(clause)
        if not clause.each:
            return [segs]
    if not (clause.each or clause.alternate) or len(segs) < 2:
        return [segs]
    extra = [s for s in segs if not s.has_head and (s.amounts or s.counts)]
    if extra:
        said = [a.text for s in segs for a in s.amounts] + [c[1] for s in segs
                                                            for c in s.counts]
        found = f'{plural(len(said), "amount")} ({", ".join(said)})'
        if clause.alternate:
            raise ParseError(f'"alternately" takes one count, how many rounds, but I found '
                             f'{found}; say one.')
        raise ParseError(f'"each" gives every move the same count, but I found {found}; '
                         'say one, or say "respectively" to pair them with the moves in '
                         'order.')
    last = segs[-1]
    if clause.alternate:
        return [segs] * _rounds(last, len(segs), max_steps)
    for seg in segs[:-1]:
        if not seg.counts and last.counts:
            seg.counts = list(last.counts)
        if not seg.amounts and last.amounts:
            seg.amounts = list(last.amounts)
    return [segs]


def _rounds(last: Segment, moves: int, max_steps: int) -> int:
    """Take the rounds of "alternately" from the count of the last move (one if none)."""
    rounds = 1
    if last.counts:
        rounds = last.counts.pop()[0]
    if not isinstance(rounds, int) or rounds < 1:
        raise ParseError(f'I cannot alternate {rounds!r} times.')
    if rounds * moves > 4 * max_steps:
        raise ParseError(f'alternating {rounds} times makes {rounds * moves} steps; '
                         f'at most {max_steps} are allowed.')
    return rounds


def _respectively(clause: Clause) -> List[Segment]:
    """
    Pair the amounts of a "respectively" clause with its moves in order.

    "Go left and up 2 and 3 times respectively" is left 2, up 3; so is "go left 2 and up 3
    respectively". A bare number takes the unit said after it ("2 and 3 times", "30 and 45
    degrees"). Any other number of amounts is refused: which move gets which would be a guess.
    """
    moves = [s for s in clause.segments if s.has_head]
    if not moves:
        return clause.segments
    said: List[Tuple[str, object, Segment]] = []
    for seg in clause.segments:
        said += [('amount', a, seg) for a in seg.amounts]
        said += [('count', c, seg) for c in seg.counts]
        if not seg.has_head and (seg.ref or seg.small or seg.dest or seg.more or seg.cancel):
            raise ParseError(f'I cannot pair {seg.text!r} with a move; say each move with '
                             'its amount.', hard=False)
    if clause.each and len(said) == 1:
        # "go left and up twice each respectively": one count for every move.
        for seg in moves:
            seg.amounts, seg.counts = [], []
        kind, value, _ = said[0]
        (moves[-1].amounts if kind == 'amount' else moves[-1].counts).append(value)
        return moves
    if clause.alternate or clause.each:
        raise ParseError('I cannot take "respectively" together with "each" or '
                         '"alternately"; say one of them.', hard=False)
    labels = [_move_label(m) for m in moves]
    if len(said) != len(moves):
        raise _unpaired(moves, labels, said)
    _spread_units(said)
    out = []
    for move, label, (kind, value, _) in zip(moves, labels, said):
        text = value.text if kind == 'amount' else value[1]
        out.append(dataclasses.replace(
            move, amounts=[value] if kind == 'amount' else [],
            counts=[value] if kind == 'count' else [], words=[label, text]))
    return out


def _unpaired(moves: List[Segment], labels: List[str], said) -> ParseError:
    """Say that the moves and the amounts of "respectively" do not pair up."""
    amounts = ', '.join(v.text if k == 'amount' else v[1] for k, v, _ in said)
    pairs = [f'{label} {n}' for n, label in enumerate(labels[:3], 2)]
    example = pairs[0] if len(pairs) == 1 else ', '.join(pairs[:-1]) + ' and ' + pairs[-1]
    return ParseError(
        f'"respectively" pairs each move with one amount, but I found '
        f'{plural(len(moves), "move")} ({", ".join(labels)}) and '
        f'{plural(len(said), "amount")} ({amounts or "none"}); say one amount '
        f'per move (for example {example!r}).')


def _spread_units(said: List[Tuple[str, object, Segment]]):
    """Give a bare number the unit said after it: "2 and 3 times", "30 and 45 degrees"."""
    unit = None
    for k in reversed(range(len(said))):
        kind, value, seg = said[k]
        if kind == 'count':
            unit = 'times'
        elif value.dim is not None:
            unit = (value.dim, value.factor)
        elif unit == 'times':
            count = int(value.value) if float(value.value).is_integer() else value.value
            said[k] = ('count', (count, f'{value.text} times'), seg)
        elif unit is not None:
            said[k] = ('amount', Amount(value.value, unit[0], unit[1], value.text), seg)


def _move_label(seg: Segment) -> str:
    """Name a move as said, without its amount: ``'left'``, ``'turn right'``."""
    if seg.action is not None:
        return seg.action.replace('_', ' ')
    words = [seg.verb_text] if seg.verb_text and seg.verb not in ('move', 'advance') \
        else []
    return ' '.join(words + [t for _, t in seg.dirs]) or seg.verb_text or 'go'
