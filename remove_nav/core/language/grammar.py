"""
A GBNF grammar (llama.cpp's constrained-sampling format) for plans of one action set.

The model can only write a JSON list of steps in the schema of DESIGN.md section 4, with action
names from the set, a non-negative number or null as the amount, and at most ``max_steps``
steps. ``[]`` is allowed: it is how the model says it found nothing to do. (Optional
characters written as ``[0-9]?`` chains made sampling several times slower than ``{1,3}``.)
"""

import json
from typing import Optional

from remove_nav.core.actions import ActionSet


def _literal(text: str) -> str:
    """Write a GBNF string literal matching ``text`` exactly."""
    return json.dumps(text)


def plan_grammar(action_set: ActionSet, max_steps: Optional[int] = None) -> str:
    """
    Write the GBNF text whose ``root`` is a list of ``{"action": <name>, "amount": <number>}``.

    The amount may also be null (the action's default).

    :param action_set: the action names allowed.
    :param max_steps: most steps; the action set's ``max_steps`` if None or larger.
    """
    names = ' | '.join(_literal(json.dumps(name)) for name in action_set.names)
    limit = action_set.max_steps if max_steps is None else min(max_steps, action_set.max_steps)
    more = max(limit - 1, 0)
    return '\n'.join((
        f'root ::= "[" ( step ( ", " step ){{0,{more}}} )? "]"',
        'step ::= "{\\"action\\": " action ", \\"amount\\": " amount "}"',
        f'action ::= {names}',
        'amount ::= "null" | number',
        'number ::= [0-9]{1,3} ( "." [0-9]{1,2} )?',
        '',
    ))
