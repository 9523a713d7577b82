"""
The RE-MOVE protocol, defined once: modes, topic names, schema ids and the JSON payloads.

Every node, runner and reader builds and checks its messages with what is here, so a payload
looks the same whether it was published live, reproduced in-process or replayed from a bag
(DESIGN.md sections 3 and 4).
"""

import enum
import json
import math
import re
from typing import Any, Mapping, Optional, Sequence, Tuple


class Mode(enum.StrEnum):
    """Who is in charge of the base (``remove/state``'s ``mode``)."""

    IDLE = 'IDLE'
    NAVIGATING = 'NAVIGATING'
    WAITING_FOR_HELP = 'WAITING_FOR_HELP'
    EXECUTING_FEEDBACK = 'EXECUTING_FEEDBACK'
    GOAL_REACHED = 'GOAL_REACHED'


HELP_REQUEST_SCHEMA = 'remove/help_request/v2'
STATE_SCHEMA = 'remove/state/v1'
ACTION_SEQUENCE_SCHEMA = 'remove/action_sequence/v1'
FEEDBACK_SCHEMA = 'remove/feedback/v1'
SIM_STATUS_SCHEMA = 'remove/sim/status/v1'


class Topic:
    """The graph's topic names (relative, so a namespace moves the whole stack)."""

    SCAN = 'scan'
    ODOM = 'odom'
    GOAL = 'goal_pose'
    CMD_VEL = 'cmd_vel'
    CLOCK = '/clock'
    COSTMAP = 'remove/costmap'
    UNCERTAINTY = 'remove/uncertainty'
    CHANGEPOINT = 'remove/changepoint'
    HELP_REQUEST = 'remove/help_request'
    INSTRUCTION = 'remove/instruction'
    ACTION_SEQUENCE = 'remove/action_sequence'
    FEEDBACK = 'remove/feedback'
    STATE = 'remove/state'
    SIM_STATUS = 'remove/sim/status'
    EMERGENCY_STOP = 'platform/emergency_stop'
    SAFETY_STOP = 'platform/safety_stop'
    MARKERS = 'remove/markers'


# Reasons a help request gives (``reason``), and who made it (``origin``).
UNCERTAINTY_ROSE = 'uncertainty rose'
EMERGENCY_STOP = 'emergency stop'
NO_PROGRESS = 'no progress'
ORIGIN_POLICY = 'policy'
ORIGIN_MONITOR = 'monitor'


def _finite(value) -> Optional[float]:
    return float(value) if value is not None and math.isfinite(value) else None


def _pose(pose) -> dict:
    return {'x': float(pose[0]), 'y': float(pose[1]), 'yaw': float(pose[2])}


def uncertainty_help(result, epistemic: float, stamp: float, pose=None, view=None) -> dict:
    """
    Build the monitor's ``remove/help_request/v2`` payload for a detector result that asked.

    :param result: the :class:`~remove_nav.core.changepoint.ChangepointResult` with ``help``.
    :param epistemic: the sample that triggered it [nats].
    :param stamp: the sample's time [s].
    :param pose: ``(x, y, yaw)`` of the robot [m, rad] in ``odom``, or None when unknown.
    :param view: what the robot saw then (a
        :class:`~remove_nav.core.view.ViewDescription`), or None when it had no cost map.
    """
    before, after, ratio = (_finite(result.mean_before), _finite(result.mean_after),
                            _finite(result.ratio))
    rise = (f'my uncertainty jumped {after / before:.0f}-fold (from {before:.3g} to '
            f'{after:.3g} nats)' if before and after is not None else 'my uncertainty jumped')
    payload = {
        'schema': HELP_REQUEST_SCHEMA, 'stamp': float(stamp), 'reason': UNCERTAINTY_ROSE,
        'origin': ORIGIN_MONITOR, 'epistemic': _finite(epistemic),
        'changepoint_probability': _finite(result.changepoint_probability),
        'mean_before': before, 'mean_after': after, 'ratio': ratio,
        'changepoint_index': result.changepoint_index,
        'message': (f'I am not sure how to go on: {rise}, so I stopped. What should I do? For '
                    'example "go forward 2 m" or "turn left 45 degrees, then forward 1 m".'),
    }
    if pose is not None:
        payload['pose'] = _pose(pose)
    payload.update(_seen(view))
    return payload


def policy_help(stamp: float, pose, reason: str, message: str,
                epistemic: Optional[float] = None, view=None) -> dict:
    """
    Build the policy's own ``remove/help_request/v2`` payload (emergency stop, no progress).

    :param view: what the robot saw then, as for :func:`uncertainty_help`.
    """
    payload = {'schema': HELP_REQUEST_SCHEMA, 'stamp': float(stamp), 'reason': reason,
               'origin': ORIGIN_POLICY, 'epistemic': _finite(epistemic), 'pose': _pose(pose),
               'message': message}
    payload.update(_seen(view))
    return payload


NO_VIEW = 'I have no cost map to tell what is around me.'
"""A request's ``description`` when the robot had no cost map to describe."""


def _seen(view) -> dict:
    """Return a request's ``description`` (text) and ``view`` (object or None)."""
    if view is None:
        return {'description': NO_VIEW, 'view': None}
    return {'description': view.description, 'view': view.payload()}


def checked_help_request(payload: Mapping[str, Any]) -> dict:
    """
    Check that a decoded ``remove/help_request``'s fields have the types readers rely on.

    ``pose`` absent or ``{x, y[, yaw]}`` of numbers, ``stamp`` absent or a number, ``reason``,
    ``origin``, ``message`` and ``description`` absent or text, ``view`` absent, null or an
    object. (The schema says what it is; this says that
    acting on it cannot fail.)

    :raises ValueError: naming the field.
    """
    pose = payload.get('pose')
    if pose is not None:
        if not isinstance(pose, dict) or not all(_is_number(pose.get(k)) for k in ('x', 'y')) \
                or not (pose.get('yaw') is None or _is_number(pose['yaw'])):
            raise ValueError(f'pose must be {{"x": m, "y": m, "yaw": rad}}, got {pose!r:.80}')
    if not (payload.get('stamp') is None or _is_number(payload['stamp'])):
        raise ValueError(f'stamp must be a number of seconds, got {payload["stamp"]!r:.80}')
    for key in ('reason', 'origin', 'message', 'description'):
        if not (payload.get(key) is None or isinstance(payload[key], str)):
            raise ValueError(f'{key} must be text, got {payload[key]!r:.80}')
    if not (payload.get('view') is None or isinstance(payload['view'], dict)):
        raise ValueError(f'view must be an object, got {payload["view"]!r:.80}')
    return dict(payload)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def republished(request: Mapping[str, Any]) -> dict:
    """Copy a request to re-publish while the robot waits (readers count it once)."""
    return dict(request, origin=ORIGIN_POLICY, republished=True)


def state_payload(mode: Mode, since: float, reason: str, goal=None, steps: Sequence = (),
                  instruction: str = '', estop: bool = False) -> dict:
    """
    Build the ``remove/state/v1`` payload.

    :param steps: the operator's steps being executed (``[{'action', 'amount'}]``), shown
        only in EXECUTING_FEEDBACK.
    :param estop: the platform's emergency stop is pressed.
    """
    payload = {'schema': STATE_SCHEMA, 'mode': str(mode), 'since': float(since),
               'reason': reason, 'estop': bool(estop)}
    if goal is not None:
        payload['goal'] = {'x': float(goal[0]), 'y': float(goal[1])}
    if mode == Mode.EXECUTING_FEEDBACK:
        payload['steps'] = list(steps)
        payload['instruction'] = instruction
    return payload


def state_goal(payload: Mapping[str, Any]) -> Optional[Tuple[float, float]]:
    """Return a ``remove/state`` payload's goal ``(x, y)`` in ``odom``; None without one."""
    goal = payload.get('goal')
    if isinstance(goal, Mapping) and _is_number(goal.get('x')) and _is_number(goal.get('y')):
        return float(goal['x']), float(goal['y'])
    return None


def action_sequence(stamp: float, command: str, steps: Sequence = (), source: str = 'parser',
                    instruction: str = '', in_reply_to: Optional[float] = None,
                    through: Sequence[int] = ()) -> dict:
    """
    Build the ``remove/action_sequence/v1`` payload (``command``: execute, cancel or resume).

    :param through: indices of the steps the person said drive through something.
    """
    payload = {'schema': ACTION_SEQUENCE_SCHEMA, 'stamp': float(stamp), 'command': command,
               'steps': list(steps), 'source': source, 'instruction': instruction[:500],
               'through': [int(i) for i in through]}
    if in_reply_to is not None:
        payload['in_reply_to'] = in_reply_to
    return payload


def through_indices(payload: Mapping[str, Any]) -> Tuple[int, ...]:
    """Return the ``through`` step indices of an action sequence payload (bad entries dropped)."""
    raw = payload.get('through')
    if not isinstance(raw, list):
        return ()
    return tuple(i for i in raw if isinstance(i, int) and not isinstance(i, bool) and i >= 0)


def feedback(stamp: float, status: str, instruction: str, message: str, **extra) -> dict:
    """Build the ``remove/feedback/v1`` payload (accepted, confirm, rejected, cancelled, info)."""
    payload = {'schema': FEEDBACK_SCHEMA, 'stamp': float(stamp), 'status': status,
               'instruction': instruction[:500], 'message': message}
    payload.update(extra)
    return payload


def encode(payload: Mapping[str, Any]) -> str:
    """Encode a payload as JSON text, as it goes on a ``std_msgs/String``."""
    return json.dumps(payload, separators=(',', ':'), allow_nan=False)


MAX_PAYLOAD_CHARS = 65536
"""Longest JSON text :func:`decode` parses: the largest payload of the protocol is a few kB."""

MAX_NESTING = 32
"""Deepest nesting of arrays and objects :func:`decode` parses (the protocol's is 3)."""

# The closing quote is optional, so a match never fails and backtracks: linear in the text
# even for an unterminated string of escaped quotes.
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"?', re.DOTALL)
_BRACKET = re.compile(r'[\[\]{}]')


def too_deep(text: str, limit: int = MAX_NESTING) -> bool:
    """
    Whether the arrays and objects of a JSON text nest more than ``limit`` deep.

    Brackets inside strings do not count. It is checked before parsing because Python's
    parser recurses once per level: ``'[' * 10000`` raises ``RecursionError``, which would
    end a node.
    """
    if text.count('[') + text.count('{') <= limit:
        return False
    depth = 0
    for bracket in _BRACKET.finditer(_STRING.sub('', text)):
        depth += 1 if bracket.group() in '[{' else -1
        if depth > limit:
            return True
    return False


def _not_a_number(name):
    # Python's parser takes NaN and Infinity, which JSON does not know (and encode refuses).
    raise ValueError(f'{name} is not a JSON number')


def _finite_float(text):
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f'{text} is out of range')
    return value


def decode_or_none(text, schema: Optional[str] = None) -> Optional[dict]:
    """:func:`decode`, or None for anything it refuses (readers that skip what they cannot use)."""
    try:
        return decode(text, schema)
    except ValueError:
        return None


def decode(text: str, schema: Optional[str] = None) -> dict:
    """
    Decode a payload from any sender's JSON text: anything on the robot's DDS domain can publish.

    :param schema: the required ``"schema"`` value, or None to accept any object.
    :raises ValueError: with a reason a person can act on (not text, too long, nested too
        deep, not JSON, NaN or infinite numbers, not an object, wrong or missing schema);
        never anything else.
    """
    if not isinstance(text, str):
        raise ValueError(f'expected JSON text, got {type(text).__name__}')
    if len(text) > MAX_PAYLOAD_CHARS:
        raise ValueError(f'{len(text)} characters, more than the {MAX_PAYLOAD_CHARS} a '
                         f'payload may have: {text[:40]!r}...')
    if too_deep(text):
        raise ValueError(f'arrays or objects nested more than {MAX_NESTING} deep: '
                         f'{text[:40]!r}...')
    try:
        payload = json.loads(text, parse_constant=_not_a_number, parse_float=_finite_float)
    except (TypeError, ValueError, RecursionError) as exc:
        raise ValueError(f'not JSON ({exc}): {text[:80]!r}') from None
    if not isinstance(payload, dict):
        raise ValueError(f'expected a JSON object, got {type(payload).__name__}')
    if schema is not None and payload.get('schema') != schema:
        raise ValueError(f'expected schema {schema!r}, got {str(payload.get("schema"))[:80]!r}')
    return payload
