"""
The configured action set as the parser's stages see it: which action does what, and its words.

Motions map to actions by what the actions *do* (their unit and velocities or grid moves), not
by their names, so an action set read from YAML gets the same grammar. An action that does none
of the known motions is still reachable by its name ("nudge forward" for ``nudge_forward``).
"""

import dataclasses
import re
from typing import Dict, List, Tuple

from remove_nav.core.actions import ActionSet
from remove_nav.core.language.parse_types import Draft, number_text, ParseError, unit_word
from remove_nav.core.language.settings import TranslatorSettings

# How an unsupported word reads in "I cannot ...".
_SAID = {'diagonally': 'go diagonally', 'diagonal': 'go diagonally',
         'sideways': 'go sideways', 'sidestep': 'step sideways', 'upstairs': 'go upstairs',
         'downstairs': 'go downstairs', 'stairs': 'take stairs', 'elevator': 'take a lift',
         'circle': 'drive in circles', 'circles': 'drive in circles', 'loop': 'drive loops',
         'pick': 'pick things up', 'grab': 'grab things', 'lift': 'lift things',
         'drop': 'drop things', 'push': 'push things', 'pull': 'pull things',
         'open': 'open things', 'close': 'close things', 'flying': 'fly', 'flies': 'fly',
         'jumps': 'jump', 'jumping': 'jump'}

_GRID_MOVES = {(0, 1): 'up', (1, 0): 'right', (0, -1): 'down', (-1, 0): 'left'}


def motion_roles(action_set: ActionSet) -> dict:
    """Map what a motion means (``forward``, ``turn_left``, ``up``...) to an action name."""
    roles = {}
    for a in action_set.actions:
        role = None
        if a.unit == 'cells':
            role = _GRID_MOVES.get((a.dx, a.dy))
        elif a.unit == 'm':
            if a.v > 0:
                role = 'forward' if a.omega == 0 else (
                    'forward_left' if a.omega > 0 else 'forward_right')
            elif a.v < 0 and a.omega == 0:
                role = 'backward'
        elif a.unit == 'deg' and a.v == 0 and a.omega:
            role = 'turn_left' if a.omega > 0 else 'turn_right'
        elif a.unit == 's' and a.v == 0 and a.omega == 0:
            role = 'stop'
        if role is not None:
            roles.setdefault(role, a.name)
    return roles


def _name_phrases(action_set: ActionSet, roles: dict) -> Dict[str, List[Tuple[tuple, str]]]:
    """Name the actions no motion reaches by their words, longest phrase first per first word."""
    phrases: Dict[str, List[Tuple[tuple, str]]] = {}
    named = set(roles.values())
    for action in action_set.actions:
        if action.name not in named:
            words = tuple(w for w in re.split(r'[\s_\-]+', action.name.lower()) if w)
            if words:
                phrases.setdefault(words[0], []).append((words, action.name))
    for first in phrases:
        phrases[first].sort(key=lambda item: -len(item[0]))
    return phrases


@dataclasses.dataclass(frozen=True)
class ActionGrammar:
    """
    One action set with what its actions mean, and the wording of messages about it.

    :param roles: action name by motion (:func:`motion_roles`).
    :param grid: the set moves on a grid (up, down, left, right) and does not turn.
    :param action_phrases: actions said by name, by first word: ``[(words, name), ...]``.
    """

    action_set: ActionSet
    settings: TranslatorSettings
    roles: dict
    grid: bool
    action_phrases: Dict[str, List[Tuple[tuple, str]]]

    @classmethod
    def of(cls, action_set: ActionSet, settings: TranslatorSettings) -> 'ActionGrammar':
        """Work out the roles and the name phrases of ``action_set``."""
        roles = motion_roles(action_set)
        grid = any(r in roles for r in ('up', 'down', 'left', 'right')) \
            and 'turn_left' not in roles and 'turn_right' not in roles
        return cls(action_set, settings, roles, grid, _name_phrases(action_set, roles))

    def role(self, role: str, said: str) -> str:
        """Return the action that does ``role``; none is an error naming what was ``said``."""
        if role in self.roles:
            return self.roles[role]
        raise ParseError(self.unsupported(said))

    def unsupported(self, said: str) -> str:
        """Say that the robot cannot do ``said``, and what it can do."""
        said = _SAID.get(said, said)
        return (f'I cannot {said}: the {self.action_set.name} actions are '
                f'{self.action_list()}.')

    def not_positive(self, draft: Draft) -> str:
        """Say that a step's amount is not more than zero."""
        unit = self.action_set[draft.action].unit
        return (f'{draft.action.replace("_", " ")} {number_text(draft.amount)} '
                f'{unit_word(draft.amount, unit)} (in {draft.text!r}): amounts must be '
                'more than zero.')

    def action_list(self) -> str:
        """Name the actions, for messages: ``'up, right, down and left'``."""
        names = [n.replace('_', ' ') for n in self.action_set.names]
        return names[0] if len(names) == 1 else ', '.join(names[:-1]) + ' and ' + names[-1]

    def example(self) -> str:
        """Give a short instruction this action set understands, for messages."""
        for role, example in (('forward', 'go forward 2 m'), ('up', 'go up twice'),
                              ('turn_left', 'turn left 90 degrees')):
            if role in self.roles:
                return example
        action = self.action_set.actions[0]
        return f'{action.name.replace("_", " ")} {number_text(action.default_amount)}'
