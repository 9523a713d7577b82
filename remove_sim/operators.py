"""
Who answers a simulated robot's help requests, by name (the commands' ``--operator``).

- ``scripted``: :class:`~remove_sim.husky_operator.ScriptedOperator`, a person who sees the
  world (the scenario's ground truth) as if standing beside the robot;
- ``described``: :class:`~remove_sim.described_operator.DescribedOperator`, a person who knows
  only what the help request says it sees.

Both answer in words through :meth:`reply`, ``(request, pose) -> Answer``.
"""

from remove_sim.described_operator import DescribedOperator
from remove_sim.husky_operator import ScriptedOperator

OPERATORS = ('scripted', 'described')


def make_operator(kind: str, obstacles, goal, seed: int = 0, phrasing: str = 'metric'):
    """
    Return the simulated person ``kind`` for one world.

    :param obstacles: the concrete scenario's obstacles (only ``scripted`` looks at them).
    :param goal: ``(x, y)`` [m] (only ``scripted`` knows it).
    :param seed: for the choice of wording.
    :param phrasing: ``scripted``'s words at an obstacle (``metric`` or ``grounded``);
        ``described`` speaks in turns and metres.
    :raises ValueError: for an unknown ``kind``, or ``grounded`` with ``described``.
    """
    if kind == 'scripted':
        return ScriptedOperator(obstacles, goal, seed=seed, phrasing=phrasing)
    if kind == 'described':
        if phrasing != 'metric':
            raise ValueError(f'the described operator speaks in turns and metres, not '
                             f'{phrasing!r}')
        return DescribedOperator(seed=seed)
    raise ValueError(f'operator must be one of {OPERATORS}, got {kind!r}')
