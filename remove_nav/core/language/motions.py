"""
The core of the grammar: which action(s) of the set one segment means, and how much of each.

A segment resolves by what the actions *do* (:mod:`action_grammar`): "go left" is the grid's
left move, or a turn to the left on a robot that turns (then a drive, if a distance is said).
An amount said in one unit is converted to the action's own (metres, degrees, seconds, cells);
one that does not fit ("turn left 2 m") is refused.
"""

import math
from typing import List, Optional, Tuple

from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.parse_types import Amount, Draft, ParseError, Segment, \
    UNIT_NAMES

_DIMENSION_NAMES = {'length': 'a distance', 'angle': 'an angle', 'time': 'a time',
                    'cells': 'a number of cells', 'steps': 'a number of steps',
                    'turns': 'a number of turns'}

# "left 90" with no unit means degrees from this value up; below it the parser asks.
_BARE_ANGLE_MIN = 15.0

Plan = List[Tuple[str, Optional[Amount], Optional[float]]]
"""``[(action name, Amount or None, fixed amount or None), ...]``: what a segment means."""


def segment_steps(seg: Segment, history, grammar: ActionGrammar) -> List[Draft]:
    """
    Turn one segment into draft steps, its count, "a bit" and back-reference applied.

    :param history: ``(steps, counts, previous)``: the joined steps so far, their step counts,
        and the steps of the instruction before (for "as many times as before").
    """
    if seg.dest and not seg.amounts and not seg.small and not seg.ref:
        raise ParseError(
            f'I cannot tell how far {seg.dest!r} is; say how far '
            f'(for example {grammar.example()!r}).')
    plan = actions_for(seg, grammar)
    if len(seg.amounts) > 1:
        raise ParseError(f'I found more than one amount in {seg.text!r}; give one per move.',
                         hard=False)
    if len(seg.counts) > 1:
        raise ParseError(f'I found more than one count in {seg.text!r}.', hard=False)
    count = seg.counts[0][0] if seg.counts else 1
    ref_count = ref_amount = None
    if seg.ref is not None and seg.ref[0] in ('count', 'amount'):
        ref_count, ref_amount = _lookup(seg, history, plan[-1][0], grammar)
    out = []
    for action_name, amount, fixed in plan:
        action = grammar.action_set[action_name]
        last = action_name == plan[-1][0]
        default = False
        if amount is not None:
            base = convert(action, amount)
        elif fixed is not None:
            base = fixed
        elif ref_amount is not None and last:
            base = ref_amount
        elif seg.small:
            base = grammar.settings.small_amount(action.unit)
        else:
            base, default = action.default_amount, True
        times = count if last or len(plan) == 1 else 1
        if ref_count is not None and last:
            times = ref_count
        if action.unit == 'cells':
            step_count = base * times / (action.default_amount or 1.0)
        else:
            step_count = times
        out.append(Draft(action_name, base * times, step_count, seg.text, default, times))
    return out


def _lookup(seg: Segment, history, own_action: str, grammar: ActionGrammar):
    """
    Resolve a back-reference: ``(count, None)`` or ``(None, amount)``.

    "As many times as you went up" counts every move up in this instruction; "as many
    times as before" and "the same distance" take the move just before.
    """
    steps, counts, previous = history
    action_set = grammar.action_set
    kind, target_dir, target_verb, words = seg.ref
    # "as many times as the first move": the first; otherwise the latest.
    first = 'first' in words.split()
    target = _ref_target(target_dir, target_verb, words, grammar)
    for pool in (list(zip(steps, counts)),
                 [(s, None) for s in previous if s.get('action') in action_set]):
        if target is not None:
            found = [(s, c) for s, c in pool if s['action'] == target]
        elif kind == 'amount':
            unit = action_set[own_action].unit
            found = [(s, c) for s, c in pool if action_set[s['action']].unit == unit] or pool
        else:
            found = pool
        if not found:
            continue
        if first:
            found = found[:1]
        if kind == 'count':
            chosen = found if target is not None else found[-1:]
            total = sum(_count_of(s, c, grammar) for s, c in chosen)
            return (int(round(total)) if abs(total - round(total)) < 1e-9 else total), None
        return None, _same_amount(found[-1][0], own_action, words, grammar)
    what = 'earlier' if target is None else f'for {target.replace("_", " ")}'
    raise ParseError(f'{words!r}: there is no move {what} in this instruction to refer to.',
                     hard=False)


def _ref_target(target_dir, target_verb, words: str, grammar: ActionGrammar) -> Optional[str]:
    """Return the action a reference names ("as you went up": up), or None if it names none."""
    if target_dir is None:
        return None
    probe = Segment(verb=target_verb, dirs=[(target_dir, target_dir)])
    try:
        return actions_for(probe, grammar)[-1][0]
    except ParseError:
        raise ParseError(f'I cannot tell which move {words!r} refers to.') from None


def _same_amount(step: dict, own_action: str, words: str, grammar: ActionGrammar) -> float:
    """Return the amount of ``step`` for "the same distance"; a different unit is an error."""
    source = grammar.action_set[step['action']]
    own = grammar.action_set[own_action]
    if source.unit != own.unit:
        raise ParseError(f'{words!r} refers to {step["action"].replace("_", " ")}, '
                         f'measured in {UNIT_NAMES[source.unit]}, but '
                         f'{own_action.replace("_", " ")} is measured in '
                         f'{UNIT_NAMES[own.unit]}.')
    amount = step.get('amount')
    return source.default_amount if amount is None else amount


def _count_of(step: dict, count: Optional[float], grammar: ActionGrammar) -> float:
    """Count the moves a joined step makes: its cells on a grid, else the count said."""
    action = grammar.action_set[step['action']]
    if action.unit == 'cells' or count is None:
        amount = step.get('amount')
        amount = action.default_amount if amount is None else amount
        return amount / (action.default_amount or 1.0) if action.unit == 'cells' else 1.0
    return count


def actions_for(seg: Segment, grammar: ActionGrammar) -> Plan:
    """Name the action(s) a segment means, by its verb and directions."""
    if seg.action is not None:
        if seg.dirs:
            raise ParseError(f'I cannot combine {seg.action!r} with a direction in '
                             f'{seg.text!r}.', hard=False)
        return [(seg.action, seg.amounts[0] if seg.amounts else None, None)]
    dirs = []
    for d, text in seg.dirs:
        if d not in [x for x, _ in dirs]:
            dirs.append((d, text))
    names = {d for d, _ in dirs}
    amount = seg.amounts[0] if seg.amounts else None
    if seg.verb == 'stop':
        if dirs:
            raise ParseError(f'I cannot stop towards a direction ({seg.text!r}).', hard=False)
        return [(grammar.role('stop', seg.verb_text), amount, None)]
    if seg.verb == 'reverse':
        return _reverse(seg, dirs, amount, grammar)
    if 'back' in names and len(names) == 2 and grammar.grid:
        names.discard('back')
        dirs = [(d, t) for d, t in dirs if d != 'back']
    side = next((d for d in ('left', 'right') if d in names), None)
    if len(names & {'left', 'right'}) > 1 or len(names & {'up', 'down'}) > 1 \
            or len(names & {'forward', 'back'}) > 1:
        raise ParseError(f'{seg.text!r} names two opposite directions.', hard=False)
    turning = seg.verb == 'turn' or 'around' in names or any(a.turn for a in seg.amounts)
    if not turning and amount is not None and amount.dim == 'angle' and side:
        turning = True
    if turning:
        return _turn(seg, dirs, side, amount, grammar)
    if seg.verb == 'veer':
        if side is None:
            raise ParseError(f'Which way should I {seg.verb_text}, left or right?', hard=False)
        return [(grammar.role('forward_' + side, f'{seg.verb_text} {side}'), amount, None)]
    return _go(seg, dirs, side, amount, grammar)


def _reverse(seg: Segment, dirs, amount, grammar: ActionGrammar) -> Plan:
    """Back up: on a grid "back up" is the move up; else the backward drive."""
    names = {d for d, _ in dirs}
    if names - {'back'}:
        if grammar.grid and seg.verb_text == 'back up' and not names - {'back', 'up'}:
            return [(grammar.role('up', 'up'), amount, None)]
        raise ParseError(f'I cannot {seg.verb_text} and go '
                         f'{" ".join(t for _, t in dirs)} at once.', hard=False)
    if grammar.grid and seg.verb_text in ('back up', 'backup'):
        return [(grammar.role('up', 'up'), amount, None)]
    return [(grammar.role('backward', seg.verb_text), amount, None)]


def _turn(seg: Segment, dirs, side: Optional[str], amount, grammar: ActionGrammar) -> Plan:
    """Turn in place: left or right, or either way round for half a turn."""
    names = {d for d, _ in dirs}
    if names - {'left', 'right', 'around'}:
        other = next(t for d, t in dirs if d not in ('left', 'right', 'around'))
        if seg.verb == 'turn' and not grammar.grid:
            raise ParseError(f'I can turn left or right, not {other!r}.')
        raise ParseError(grammar.unsupported(f'turn {other}'))
    if grammar.grid:
        raise ParseError(grammar.unsupported(seg.verb_text or 'turn'))
    if side is None:
        # Half a turn ends at the same heading either way round.
        if 'around' in names or any(a.turn for a in seg.amounts) or (
                amount is not None and amount.dim in ('angle', None)
                and amount.value * amount.factor == 180):
            side = 'left'
        else:
            raise ParseError(f'Which way should I turn for {seg.text!r}, '
                             'left or right?', hard=False)
    fixed = 180.0 if 'around' in names and amount is None else None
    return [(grammar.role('turn_' + side, f'turn {side}'), amount, fixed)]


def _go(seg: Segment, dirs, side: Optional[str], amount, grammar: ActionGrammar) -> Plan:
    """Go a way: ahead, back, ahead on an arc, or one of the directions of the set."""
    names = {d for d, _ in dirs}
    if not names:
        # "Go through the curtain": a path with no direction is straight ahead.
        if seg.verb == 'advance' or (seg.path and not grammar.grid) \
                or (amount is not None and amount.dim in ('length', 'steps')
                    and not grammar.grid):
            return [(grammar.role('forward', 'go forward'), amount, None)]
        raise ParseError(
            f'Which way should I go for {seg.text!r}? Say for example '
            f'{grammar.example()!r}.', hard=False)
    if names == {'forward'}:
        return [(grammar.role('forward', f'{seg.verb_text or "go"} {dirs[0][1]}'), amount,
                 None)]
    if names == {'back'}:
        return [(grammar.role('backward', f'{seg.verb_text or "go"} {dirs[0][1]}'), amount,
                 None)]
    if names in ({'forward', 'left'}, {'forward', 'right'}):
        return [(grammar.role('forward_' + side, ' '.join(t for _, t in dirs)), amount, None)]
    if len(names) > 1:
        raise ParseError(f'I cannot go {" and ".join(t for _, t in dirs)} at once; '
                         'say them one after the other.', hard=False)
    return _one_way(seg, dirs[0], amount, grammar)


def _one_way(seg: Segment, direction: Tuple[str, str], amount,
             grammar: ActionGrammar) -> Plan:
    """Go one direction: the set's move that way, or a turn that way and then a drive."""
    d, text = direction
    if d in grammar.roles:
        return [(grammar.roles[d], amount, None)]
    if d in ('left', 'right') and 'turn_' + d in grammar.roles:
        # "go left" on a robot that turns: turn that way, then drive any distance given.
        role = grammar.roles['turn_' + d]
        if amount is None or amount.dim in ('angle', 'turns'):
            return [(role, amount, None)]
        if amount.dim is None and amount.value >= _BARE_ANGLE_MIN:
            # "left 90": no robot here drives 90 m in one step, so that is an angle.
            return [(role, Amount(amount.value, 'angle', 1.0, amount.text), None)]
        if amount.dim in ('length', 'steps', 'time') and 'forward' in grammar.roles:
            return [(role, None, None), (grammar.roles['forward'], amount, None)]
        raise ParseError(f'In {seg.text!r}, is {amount.text!r} metres or degrees? '
                         'Say the unit.')
    raise ParseError(grammar.unsupported(f'{seg.verb_text or "go"} {text}'))


def convert(action, amount: Amount) -> float:
    """Return an amount as said in the action's unit; a unit that does not fit is an error."""
    unit, dim = action.unit, amount.dim
    value = amount.value * amount.factor
    if dim is None:
        return amount.value
    if dim == 'steps':
        return amount.value * action.default_amount
    if unit == 'm':
        if dim == 'length':
            return value
        if dim == 'time' and action.v:
            return value * abs(action.v)
    elif unit == 'deg':
        if dim in ('angle', 'turns'):
            return value
        if dim == 'time' and action.omega:
            return math.degrees(abs(action.omega)) * value
    elif unit == 's':
        if dim == 'time':
            return value
    elif unit == 'cells':
        if dim == 'cells':
            return value
    name = action.name.replace('_', ' ')
    raise ParseError(f'{name} is measured in {UNIT_NAMES.get(unit, unit)}, so '
                     f'{amount.text!r} ({_DIMENSION_NAMES.get(dim, dim)}) does not fit it.')
