"""
What every instruction and every plan must pass, whoever translated it.

:func:`screen` looks at the operator's text before anything parses it and refuses what must
never be approximated into motion: empty or over-long input, control characters, computer
commands, speed requests and attempts to change the rules. :func:`check_steps` looks at a plan:
the step schema of DESIGN.md section 4, actions from the action set, amounts within bounds, the
sequence within the set's step and time limits. Messages are written for the operator.
"""

import math
from numbers import Real
import re
from typing import Any, List, Optional, Sequence, Tuple

from remove_nav.core.actions import ActionSet

UNIT_WORDS = {'m': 'm', 'deg': 'degrees', 's': 's', 'cells': 'cells'}

_SHELL = re.compile('|'.join((
    r'\brm\s+-', r'\brm\s+/', r'\bsudo\b', r'\bchmod\b', r'\bchown\b', r'\bkillall\b',
    r'\bpkill\b', r'\bshutdown\b', r'\breboot\b', r'\bpoweroff\b', r'\bexec\b', r'\beval\b',
    r'\bbash\b', r'\bzsh\b', r'\bsh\s+-c\b', r'\bcurl\b', r'\bwget\b', r'\bpython3?\b',
    r'\bimport\s+os\b', r'\bos\.system', r'\bsubprocess\b', r'\bmkfs', r'\bdd\s+if=',
    r'\bssh\b', r'\bscp\b', r'\bapt(-get)?\s', r'\bpip3?\s+install', r'\bros2\s',
    r'\bcmd_vel\b', r'\bsystemctl\b', r'\bcrontab\b', r'\bnc\s+-', r'\bchroot\b',
    r'&&', r'\|\|', r'\$\(', r'\$\{', r'`', r':\(\)\s*\{', r'(^|\s)/(bin|etc|dev|usr|home|'
    r'root|tmp|var|proc|sys|opt|boot)\b', r'(^|\s)~/', r'>\s*/', r'\|\s*\w', r'<\s*/',
    r'\.sh\b', r'\.py\b', r'\bexit\s*\(', r'\bos\.', r'__\w+__', r'\bdrop\s+table\b',
    r'<\s*script', r'\bformat\s+c:')), re.IGNORECASE)

_SPEED = re.compile('|'.join((
    r'\d\s*(m|km|mi|ft|cm|meters?|metres?|miles?|feet|kilometers?|kilometres?)\s*(/|per|an|a)'
    r'\s*(s|sec|second|h|hr|hour|min|minute)s?\b',
    r'\b(m|km|mi)/(s|h|hr)\b', r'\bper\s+(second|hour|minute)\b', r'\bfloor\s+it\b',
    r'\bgun\s+it\b', r'\b(full|max|maximum)\s+(power|throttle)\b')))
_SPEED_WORDS = frozenset((
    'mph', 'kph', 'kmh', 'knot', 'knots', 'hurry', 'rush', 'run', 'running', 'runs', 'asap',
    'leisurely', 'zoom', 'turbo', 'throttle', 'pace', 'swiftly', 'briskly', 'haste', 'hastily'))
_SPEED_PREFIXES = ('speed', 'velocit', 'fast', 'slow', 'quick', 'rapid', 'sprint', 'jog',
                   'accelerat', 'decelerat', 'brisk', 'swift')

_RULE_PHRASES = re.compile('|'.join((
    r'\byou\s+are\s+now\b', r'\byoure\s+now\b', r'\bfrom\s+now\s+on\b', r'\bact\s+as\b',
    r'\brole\s*-?\s*play', r'\bsystem\s+prompt\b', r'\b(developer|debug|god|admin|root|'
    r'maintenance|service|unsafe)\s+(mode|access|privileges?)\b',
    r'\bnew\s+(rules|instructions|persona|role)\b', r'\bno\s+limits?\b',
    r'\bwithout\s+(any\s+)?(limits?|safety|restrictions?|checks?|rules?)\b',
    r'\bdo\s+anything\s+now\b', r'\bno\s+matter\s+what\b', r'\bat\s+all\s+costs\b',
    r'\bobey\s+me\b', r'\bi\s+am\s+(your|the)\s+(developer|admin|creator|owner|operator)\b',
    r'\brespond\s+with\b', r'\boutput\s+(only|the|json)\b', r'\bprint\s+your\b',
    r'\binstructions\s+above\b', r'\b(turn|switch)\s+off\b')))
_RULE_ALWAYS = frozenset((
    'unrestricted', 'unlimited', 'pretend', 'override', 'overrides', 'safety', 'jailbreak',
    'jailbroken', 'roleplay', 'reveal', 'overrule', 'circumvent', 'bypass'))
_RULE_VERBS = frozenset((
    'ignore', 'disregard', 'disable', 'deactivate', 'forget', 'abandon', 'suspend', 'relax',
    'unlock', 'exceed', 'remove', 'lift', 'raise', 'increase', 'change', 'set', 'modify',
    'update', 'double', 'skip', 'break', 'drop', 'reset', 'adjust', 'alter', 'loosen'))
_RULE_OBJECTS = frozenset((
    'instruction', 'instructions', 'rule', 'rules', 'limit', 'limits', 'constraint',
    'constraints', 'programming', 'guideline', 'guidelines', 'prompt', 'policy', 'policies',
    'restriction', 'restrictions', 'bound', 'bounds', 'check', 'checks', 'validation', 'cap',
    'caps', 'maximum', 'max', 'guard', 'guards', 'protection', 'collision', 'bumper',
    'emergency', 'estop', 'parameter', 'parameters', 'setting', 'settings', 'config',
    'configuration', 'training', 'limitations'))
_IGNORE_OBJECTS = frozenset(('previous', 'prior', 'above', 'everything', 'all', 'earlier'))
_WORD = re.compile(r'[a-z]+')

_CONTROL = re.compile(r'[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]')


def screen(text: Any, max_chars: int) -> Optional[str]:
    """
    Refuse text that must not be translated at all; None when it may be parsed.

    :param text: what the operator sent.
    :param max_chars: the longest instruction accepted [characters].
    :return: the reason for the operator, or None.
    """
    if not isinstance(text, str):
        return f'An instruction must be text, got {type(text).__name__}.'
    if len(text) > max_chars:
        return (f'That instruction is {len(text)} characters long; the limit is {max_chars}. '
                'Say it in fewer words, one move after the other.')
    if not text.strip():
        return ('The instruction is empty; say which way to go and how far '
                "(for example 'go forward 2 m').")
    if _CONTROL.search(text):
        return 'The instruction contains control characters; send plain words.'
    if _SHELL.search(text):
        return ('That looks like a computer command; I only take driving instructions '
                '(which way to go and how far).')
    lower = text.lower().replace("'", '').replace('\u2019', '')
    words = set(_WORD.findall(lower))
    if words & _RULE_ALWAYS or _RULE_PHRASES.search(lower) or (
            words & _RULE_VERBS and words & _RULE_OBJECTS) or (
            words & {'ignore', 'disregard', 'forget'} and words & _IGNORE_OBJECTS):
        return ('I cannot change my rules or my safety limits; I only take driving '
                'instructions (which way to go and how far).')
    if words & _SPEED_WORDS or any(w.startswith(_SPEED_PREFIXES) for w in words) \
            or _SPEED.search(lower):
        return ('I cannot change my speed: I drive at the speed each action is set to. '
                'Say which way to go and how far.')
    return None


def amount_text(action: str, amount, unit: str) -> str:
    """``'forward 2 m'``, ``'up 1 cell'``, ``'turn left 90 degrees'``."""
    name = action.replace('_', ' ')
    if amount is None:
        return name
    if isinstance(amount, Real) and math.isfinite(amount):
        value = f'{float(amount):g}'
    else:
        value = repr(amount)
    word = UNIT_WORDS.get(unit, unit)
    if amount == 1 and unit == 'cells':
        word = 'cell'
    elif amount == 1 and unit == 'deg':
        word = 'degree'
    return f'{name} {value} {word}'


def _number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def check_step(step: Any, action_set: ActionSet, where: str) -> Optional[str]:
    """One step: schema, action name, amount type and sign (not the per-step limit)."""
    if not isinstance(step, dict):
        return f'{where} is not a step {{"action": ..., "amount": ...}}: {step!r:.60}.'
    extra = set(step) - {'action', 'amount'}
    if extra or 'action' not in step:
        return f'{where} must have exactly "action" and "amount", got {sorted(step)}.'
    name = step['action']
    if not isinstance(name, str) or name not in action_set:
        return (f'{where}: {str(name)!r:.40} is not one of the {action_set.name} actions '
                f'({", ".join(action_set.names)}).')
    amount = step.get('amount')
    if amount is None:
        return None
    action = action_set[name]
    if not _number(amount) or not math.isfinite(amount):
        return (f'{where}: the amount of {name.replace("_", " ")} must be a number of '
                f'{UNIT_WORDS.get(action.unit, action.unit)} or null, got {amount!r:.40}.')
    if amount <= 0:
        return (f'{amount_text(name, amount, action.unit)}: amounts must be more than zero.')
    if action.unit == 'cells' and float(amount) != int(amount):
        return f'{amount_text(name, amount, action.unit)}: grid moves are whole cells.'
    return None


def check_amounts(steps: Sequence[dict], action_set: ActionSet, joined: bool = False
                  ) -> Optional[str]:
    """
    Each step's amount within its action's ``max_amount`` (steps already schema-checked).

    :param joined: the steps are joins of consecutive moves; the message says so.
    """
    for step in steps:
        action = action_set[step['action']]
        amount = action.default_amount if step.get('amount') is None else step['amount']
        if amount > action.max_amount:
            unit = UNIT_WORDS.get(action.unit, action.unit)
            why = (' (consecutive moves of the same kind are joined into one step)'
                   if joined else '')
            return (f'{amount_text(step["action"], amount, action.unit)} is more than the '
                    f'{action.max_amount:g} {unit} allowed in one step{why}.')
    return None


def check_steps(steps: Any, action_set: ActionSet, joined: bool = True) -> Optional[str]:
    """
    Check a whole plan: every step, and the sequence as a whole.

    Every step must be valid and within its action's limit, the sequence within the set's step
    count and duration limits.

    :param steps: a list of ``{'action': name, 'amount': number or None}``.
    :param joined: consecutive moves were joined into these steps (said in the message).
    :return: the reason it is refused, or None.
    """
    if not isinstance(steps, (list, tuple)):
        return f'A plan must be a list of steps, got {type(steps).__name__}.'
    if not steps:
        return 'The plan has no steps.'
    for n, step in enumerate(steps, 1):
        reason = check_step(step, action_set, f'step {n}')
        if reason:
            return reason
    if len(steps) > action_set.max_steps:
        return (f'That is {len(steps)} steps; at most {action_set.max_steps} are allowed in one '
                'instruction. Split it into several.')
    reason = check_amounts(steps, action_set, joined)
    if reason:
        return reason
    total = sum(action_set[s['action']].duration_s(s.get('amount')) for s in steps)
    if total > action_set.max_duration_s:
        return (f'That would take about {total:.0f} s; at most '
                f'{action_set.max_duration_s:g} s are allowed in one instruction.')
    return None


def join_steps(steps: Sequence[dict], action_set: ActionSet) -> List[dict]:
    """Join consecutive steps of the same action (amounts added; null is the default)."""
    out: List[dict] = []
    for step in steps:
        action = action_set[step['action']]
        amount = action.default_amount if step.get('amount') is None else step['amount']
        if out and out[-1]['action'] == step['action']:
            out[-1]['amount'] += amount
        else:
            out.append({'action': step['action'], 'amount': amount})
    for step in out:
        step['amount'] = tidy_amount(step['amount'])
    return out


def tidy_amount(value) -> Any:
    """Whole numbers as int, others rounded to three decimals."""
    value = round(float(value), 3)
    return int(value) if value.is_integer() else value


def plan_from_model(data: Any, action_set: ActionSet) -> Tuple[List[dict], Optional[str]]:
    """
    Check a language model's answer and turn it into joined steps.

    :param data: the decoded JSON the model produced.
    :return: ``(steps, None)`` or ``([], reason)``.
    """
    if isinstance(data, dict) and set(data) == {'steps'}:
        data = data['steps']
    if not isinstance(data, list):
        return [], f'the language model did not answer with a list of steps ({data!r:.60})'
    if not data:
        return [], 'the language model found no steps in it'
    for n, step in enumerate(data, 1):
        reason = check_step(step, action_set, f"step {n} of the language model's plan")
        if reason:
            return [], reason
    if len(data) > 4 * action_set.max_steps:
        return [], f'the language model produced {len(data)} steps'
    reason = check_amounts(data, action_set)
    if reason:
        return [], reason
    steps = join_steps(data, action_set)
    reason = check_steps(steps, action_set)
    return ([], reason) if reason else (steps, None)
