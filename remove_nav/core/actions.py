"""
Discrete action sets (``config/actions/*.yaml``).

They are the vocabulary shared by the policy, the language translator and the step executor.
"""

import dataclasses
import math
import pathlib
from typing import Mapping, Optional, Tuple

from remove_nav.core.paths import config_dir
from remove_nav.core.settings import ConfigError
import yaml

UNITS = ('m', 'deg', 's', 'cells')


@dataclasses.dataclass(frozen=True)
class Action:
    """
    One discrete action.

    :param name: e.g. ``forward``.
    :param unit: what a step's amount measures: ``m``, ``deg``, ``s`` or ``cells``.
    :param v: linear velocity [m/s] (continuous sets), else 0.
    :param omega: angular velocity [rad/s], positive = left (REP-103), else 0.
    :param dx, dy: grid move per unit [cells] (grid sets), else 0.
    """

    name: str
    unit: str
    default_amount: float
    max_amount: float
    v: float = 0.0
    omega: float = 0.0
    dx: int = 0
    dy: int = 0

    def duration_s(self, amount: Optional[float]) -> float:
        """Nominal time to carry out ``amount`` (None: the default) at this action's speed."""
        amount = self.default_amount if amount is None else amount
        if self.unit == 'm':
            return amount / abs(self.v) if self.v else math.inf
        if self.unit == 'deg':
            return math.radians(amount) / abs(self.omega) if self.omega else math.inf
        if self.unit == 's':
            return amount
        return 0.0


@dataclasses.dataclass(frozen=True)
class ActionSet:
    """An ordered set of actions plus the limits any sequence of them must respect."""

    name: str
    actions: Tuple[Action, ...]
    max_steps: int = 20
    max_duration_s: float = 60.0

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(a.name for a in self.actions)

    def __getitem__(self, name: str) -> Action:
        for action in self.actions:
            if action.name == name:
                return action
        raise KeyError(f'action {name!r} is not in the {self.name} action set {self.names}')

    def __contains__(self, name) -> bool:
        return name in self.names

    def __len__(self) -> int:
        return len(self.actions)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def velocities(self):
        """Return the ``(A, 2)`` list of ``(v, omega)`` per action, in action order."""
        return [(a.v, a.omega) for a in self.actions]

    def to_mapping(self) -> dict:
        return {'name': self.name,
                'actions': {a.name: {k: v for k, v in dataclasses.asdict(a).items()
                                     if k != 'name'} for a in self.actions},
                'limits': {'max_steps': self.max_steps, 'max_duration_s': self.max_duration_s}}

    @classmethod
    def from_mapping(cls, data: Mapping, source: str = '<mapping>') -> 'ActionSet':
        if not isinstance(data, Mapping) or not isinstance(data.get('actions'), Mapping) \
                or not data['actions']:
            raise ConfigError(f'{source}: expected a mapping with a non-empty "actions" mapping')
        actions = []
        for name, spec in data['actions'].items():
            where = f'{source}: action {name!r}'
            if not isinstance(spec, Mapping):
                raise ConfigError(f'{where}: expected a mapping, got {spec!r}')
            unknown = set(spec) - {f.name for f in dataclasses.fields(Action)}
            if unknown:
                raise ConfigError(f'{where}: unknown field(s) {sorted(unknown)}')
            try:
                action = Action(name=str(name), unit=str(spec['unit']),
                                default_amount=float(spec['default_amount']),
                                max_amount=float(spec['max_amount']),
                                v=float(spec.get('v', 0.0)), omega=float(spec.get('omega', 0.0)),
                                dx=int(spec.get('dx', 0)), dy=int(spec.get('dy', 0)))
            except KeyError as exc:
                raise ConfigError(f'{where}: missing field {exc.args[0]!r}') from None
            except (TypeError, ValueError) as exc:
                raise ConfigError(f'{where}: {exc}') from None
            if action.unit not in UNITS:
                raise ConfigError(f'{where}: unit must be one of {UNITS}, got {action.unit!r}')
            if not 0 <= action.default_amount <= action.max_amount:
                raise ConfigError(f'{where}: need 0 <= default_amount <= max_amount')
            actions.append(action)
        limits = data.get('limits', {}) or {}
        return cls(name=str(data.get('name', source)), actions=tuple(actions),
                   max_steps=int(limits.get('max_steps', 20)),
                   max_duration_s=float(limits.get('max_duration_s', 60.0)))


def load_action_set(name_or_path) -> ActionSet:
    """
    Load a shipped action set by name (``husky``, ``grid``) or from a YAML path.

    :raises ConfigError: naming the file and what is wrong with it.
    """
    path = pathlib.Path(name_or_path)
    actions_dir = config_dir() / 'actions'
    if not path.suffix and not path.exists():
        path = actions_dir / f'{name_or_path}.yaml'
    if not path.is_file():
        shipped = sorted(p.stem for p in actions_dir.glob('*.yaml'))
        raise ConfigError(f'no action set {str(name_or_path)!r}: not a file, and the shipped '
                          f'sets are {shipped}')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML: {exc}') from None
    return ActionSet.from_mapping(data, str(path))
