"""
The parser's last stage: clauses to drafts, and drafts joined into the steps of a plan.

Consecutive steps of the same action are joined into one, amounts added ("go left twice" and
"left, left" are both ``left 2``); the action set's per-step limit then applies to the joined
step, so a limit cannot be dodged by saying a move in pieces. "The same again" repeats the
clause before it, a list said with commas counting as one; "repeat that" after "and" repeats the
move before it; a cancel drops what came before it. A drive said with no distance and then
continued ("drive through the cloth, about 2 m more") goes the distance said, not its default
plus that.
"""

import dataclasses
import math
from typing import List, Sequence

from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.distribution import expand, join_clauses
from remove_nav.core.language.motions import segment_steps
from remove_nav.core.language.parse_types import Clause, Draft, MORE_OF_A_COUNT, ParseError, \
    says_through, Segment, THROUGH_MARK
from remove_nav.core.language.validation import tidy_amount


def resolve(clauses: List[Clause], previous: Sequence[dict], grammar: ActionGrammar):
    """
    Resolve clauses to ``(steps, drafts, command)``.

    :param previous: the steps of the instruction before, for "do that again" when this one
        has nothing to refer to.
    :return: the joined steps (a step said to go through something carries
        :data:`~parse_types.THROUGH_MARK`), the drafts as said, and ``'stop'`` for a bare stop,
        ``'cancel'`` for a cancel that leaves nothing, else None.
    """
    _read_same(clauses)
    clauses = join_clauses(clauses)
    if _bare_stop(clauses) and 'stop' not in grammar.roles:
        return [], [], 'stop'
    plan = _Plan(grammar, previous)
    for clause in clauses:
        plan.add_clause(clause)
    command = None
    if not plan.steps and plan.cancelled:
        command = 'cancel'
    elif _bare_stop(clauses):
        command = 'stop'
    for step in plan.steps:
        step['amount'] = tidy_amount(step['amount'])
    return plan.steps, plan.drafts, command


def _read_same(clauses: List[Clause]):
    """Read "the same": "then right the same" is the same amount; "then the same" is again."""
    for clause in clauses:
        for seg in clause.segments:
            if seg.ref is not None and seg.ref[0] == 'same':
                seg.ref = ('amount' if seg.has_head else 'repeat',) + seg.ref[1:]


def _bare_stop(clauses: List[Clause]) -> bool:
    return len(clauses) == 1 and len(clauses[0].segments) == 1 \
        and clauses[0].segments[0].verb == 'stop' and not clauses[0].segments[0].has_modifier


class _Plan:
    """
    The steps made so far, joined, and what a reference made next refers to.

    :param counts: per joined step, how many moves it is (for "as many times as").
    :param last_clause: the drafts of the clause before ("the same again").
    :param last_segment: the drafts of the segment before ("..., and repeat that").
    """

    def __init__(self, grammar: ActionGrammar, previous: Sequence[dict]):
        self.grammar = grammar
        self.previous = previous
        self.steps: List[dict] = []
        self.counts: List[float] = []
        self.drafts: List[Draft] = []
        self.last_clause: List[Draft] = []
        self.last_segment: List[Draft] = []
        self.produced: List[Draft] = []
        self.cancelled = False

    def add_clause(self, clause: Clause):
        listed = clause.listed
        self.produced = []
        for group in expand(clause, self.grammar.action_set.max_steps):
            for seg in group:
                self._add_segment(seg)
        if self.produced:
            # "go up, right, then the same again": a list said with commas is one run.
            self.last_clause = self.last_clause + self.produced \
                if listed and self.last_clause else self.produced

    def _add_segment(self, seg: Segment):
        # "Repeat that" after "and" repeats the move before it, not the clause.
        before = self.last_clause if not self.produced else self.last_segment
        if seg.cancel:
            self.steps.clear()
            self.counts.clear()
            self.drafts.clear()
            self.produced = []
            self.cancelled = True
            return
        new = self._drafts_of(seg, before)
        inherited = False
        if _continues(seg, new, self.drafts, self.grammar):
            new, inherited = self._continue(new)
        self.last_segment = new
        for d in new:
            self._add_draft(d, says_through(seg) or inherited)

    def _drafts_of(self, seg: Segment, before: List[Draft]) -> List[Draft]:
        if seg.ref is not None and seg.ref[0] in ('repeat', 'repeat_all') and not seg.has_head:
            return _repeat(seg, before, self.drafts, self.previous, self.grammar)
        if not seg.has_head and seg.more and seg.counts:
            seg.ref = ('repeat', None, None, 'more')
            return _repeat(seg, before, self.drafts, self.previous, self.grammar)
        return segment_steps(seg, (self.steps, self.counts, self.previous), self.grammar)

    def _continue(self, new: List[Draft]):
        """
        Take back the default of the drive ``new`` continues; return (drafts, through).

        "Drive through the cloth, about 2 m more": the 2 m is how far that drive goes, not
        2 m after a made-up default one; the drive keeps going through if it went through.
        """
        said = self.drafts.pop()
        if self.produced and self.produced[-1] is said:
            self.produced.pop()
        inherited = self.steps[-1].get(THROUGH_MARK, False)
        self.steps[-1]['amount'] -= said.amount
        self.counts[-1] -= said.count
        if self.steps[-1]['amount'] <= 1e-9:
            self.steps.pop()
            self.counts.pop()
        return [dataclasses.replace(new[0], text=f'{said.text} {new[0].text}')], inherited

    def _add_draft(self, d: Draft, through_said: bool):
        """Add a draft, joined to the step before when it is the same action."""
        if not (d.amount > 0 and math.isfinite(d.amount)):
            raise ParseError(self.grammar.not_positive(d))
        self.drafts.append(d)
        self.produced.append(d)
        through = through_said and d.action != 'stop'
        steps, counts = self.steps, self.counts
        if steps and steps[-1]['action'] == d.action and \
                steps[-1].get(THROUGH_MARK, False) == through:
            steps[-1]['amount'] += d.amount
            counts[-1] += d.count
        else:
            steps.append({'action': d.action, 'amount': d.amount})
            if through:
                steps[-1][THROUGH_MARK] = True
            counts.append(d.count)


def _continues(seg: Segment, new: List[Draft], drafts: List[Draft],
               grammar: ActionGrammar) -> bool:
    """
    Tell whether ``seg`` goes on with the drive before it, which had no distance said.

    So it does in "drive through the cloth, about 2 m more" and "go through the curtain and
    keep going for 2 m".
    """
    if len(new) != 1 or not drafts or not seg.amounts or seg.counts or seg.ref:
        return False
    if not seg.more and not (seg.verb == 'advance' and not seg.dirs and not seg.action):
        return False
    said = drafts[-1]
    return said.default and said.action == new[0].action \
        and grammar.action_set[said.action].unit == 'm'


def _repeat(seg: Segment, last_clause: List[Draft], drafts: List[Draft],
            previous: Sequence[dict], grammar: ActionGrammar) -> List[Draft]:
    """Repeat what ``seg`` refers to, the number of times it says."""
    action_set = grammar.action_set
    times = 1
    if seg.counts:
        times = seg.counts[0][0]
    if not isinstance(times, int) or times < 1:
        raise ParseError(f'I cannot repeat something {times!r} times.')
    if seg.ref[0] == 'repeat_all':
        source = list(drafts)
    else:
        source = list(last_clause)
    if not source and previous:
        source = [Draft(s['action'], s['amount'] if s.get('amount') is not None
                        else action_set[s['action']].default_amount, 1.0,
                        'the previous instruction')
                  for s in previous if s.get('action') in action_set]
    if not source:
        raise ParseError(f'There is nothing before {seg.ref[3]!r} to repeat; say what to do.',
                         hard=False)
    if seg.ref[0] == 'repeat' and seg.ref[3] in MORE_OF_A_COUNT and len(source) == 1 \
            and source[0].times > 1:
        # "left three times and once more" is left four times, not six.
        d = source[0]
        return [dataclasses.replace(d, amount=d.amount / d.times * times,
                                    count=d.count / d.times * times, times=times,
                                    text=seg.text)]
    if times * len(source) > 4 * action_set.max_steps:
        raise ParseError(f'repeating that {times} times makes too many steps; at most '
                         f'{action_set.max_steps} are allowed.')
    return [dataclasses.replace(d, text=seg.text) for _ in range(times) for d in source]
