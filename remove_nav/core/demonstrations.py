"""
Demonstrations: the data the ensemble learns from (PAPER.md section 1).

Also the snapping of continuous velocity commands to the discrete action set.

Each record pairs the observation at step t (the cost map and the goal distance) with the
action taken from step t to t+1, chosen after that observation. They come from the scripted
expert in the simulator (``remove_sim.demonstrations``) or from a bag of a person driving
(``remove_nav.bags.reading``).

File format (``.npz``, DESIGN.md section 4)::

    costmaps       (N, L, L) float16   cost maps, CostmapBuilder layout
    goal_distances (N,) float32        [m]
    poses          (N, 3) float32      x, y, yaw in the odom frame [m, m, rad]
    goals          (N, 2) float32      [m]
    actions        (N,) int16          index into action_names
    episode_ids    (N,) int32
    times          (N,) float32        episode time [s]
    action_names   (A,) str
    config         () str              JSON: costmap settings, action set, source, seed, ...
"""

import dataclasses
import json
import pathlib
from typing import Sequence
import zipfile

import numpy as np

from remove_nav.core.actions import ActionSet

KEYS = ('costmaps', 'goal_distances', 'poses', 'goals', 'actions', 'episode_ids', 'times',
        'action_names', 'config')


class DemonstrationError(ValueError):
    """A demonstrations file that cannot be used, naming the file and what is wrong."""


@dataclasses.dataclass
class Demonstrations:
    """In-memory demonstrations; see the module docstring for the arrays."""

    costmaps: np.ndarray
    goal_distances: np.ndarray
    poses: np.ndarray
    goals: np.ndarray
    actions: np.ndarray
    episode_ids: np.ndarray
    times: np.ndarray
    action_names: tuple
    config: dict
    episodes_succeeded: int = 0

    def __len__(self):
        return len(self.actions)

    @property
    def episodes(self) -> int:
        return int(len(np.unique(self.episode_ids)))

    def save(self, path):
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path, costmaps=self.costmaps.astype(np.float16),
            goal_distances=self.goal_distances.astype(np.float32),
            poses=self.poses.astype(np.float32), goals=self.goals.astype(np.float32),
            actions=self.actions.astype(np.int16), episode_ids=self.episode_ids.astype(np.int32),
            times=self.times.astype(np.float32), action_names=np.array(self.action_names),
            config=np.array(json.dumps(dict(self.config,
                                            episodes_succeeded=self.episodes_succeeded))))

    @classmethod
    def load(cls, path) -> 'Demonstrations':
        """
        Load demonstrations from a ``.npz`` file in the format above.

        :raises DemonstrationError: when the file is missing, corrupt or incomplete.
        """
        path = pathlib.Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [k for k in KEYS if k not in data.files]
                if missing:
                    raise DemonstrationError(f'{path}: not a remove_nav demonstrations file, '
                                             f'missing {missing}')
                arrays = {k: data[k] for k in KEYS}
        except DemonstrationError:
            raise
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            # A file cut short (still being written, a copy stopped) is a broken zip.
            raise DemonstrationError(f'{path}: cannot read demonstrations: {exc}') from None
        n = len(arrays['actions'])
        bad = [k for k in KEYS[:7] if len(arrays[k]) != n]
        if bad:
            raise DemonstrationError(f'{path}: arrays {bad} do not have {n} rows like actions')
        config = json.loads(str(arrays['config']))
        return cls(costmaps=arrays['costmaps'], goal_distances=arrays['goal_distances'],
                   poses=arrays['poses'], goals=arrays['goals'], actions=arrays['actions'],
                   episode_ids=arrays['episode_ids'], times=arrays['times'],
                   action_names=tuple(str(a) for a in arrays['action_names']), config=config,
                   episodes_succeeded=int(config.get('episodes_succeeded', 0)))


def concatenate(parts: Sequence[Demonstrations], names: Sequence[str]) -> Demonstrations:
    """
    Join demonstrations recorded with the same action set and cost map, episodes kept apart.

    The result's config is the first part's with ``sources``: each part's name, source, seed
    and size.

    :param names: what to call each part in errors and in ``sources`` (its file name).
    :raises DemonstrationError: when the parts' action sets or cost maps differ.
    """
    first = parts[0]
    for part, name in zip(parts[1:], names[1:]):
        for key in ('action_set', 'costmap'):
            if part.config.get(key) != first.config.get(key):
                raise DemonstrationError(
                    f'{name}: its {key} differs from that of {names[0]}; demonstrations to '
                    f'train on together must be recorded with the same {key}')
        if part.action_names != first.action_names:
            raise DemonstrationError(f'{name}: actions {part.action_names} differ from '
                                     f'{first.action_names} of {names[0]}')
    sources = [{'name': str(name), 'source': part.config.get('source'),
                'seed': part.config.get('seed'), 'steps': len(part),
                'episodes': part.episodes} for part, name in zip(parts, names)]
    ids, offset = [], 0
    for part in parts:
        ids.append(part.episode_ids.astype(np.int64) + offset)
        offset = int(ids[-1].max()) + 1 if len(part) else offset

    def joined(key):
        return np.concatenate([getattr(part, key) for part in parts])

    return Demonstrations(
        costmaps=joined('costmaps'), goal_distances=joined('goal_distances'),
        poses=joined('poses'), goals=joined('goals'), actions=joined('actions'),
        episode_ids=np.concatenate(ids), times=joined('times'),
        action_names=first.action_names, config=dict(first.config, sources=sources),
        episodes_succeeded=sum(part.episodes_succeeded for part in parts))


# The expert drives until the goal: it never stops or reverses on the way (stopping at the goal
# is the state machine's job, not the policy's).
DRIVING_ACTIONS = ('forward', 'forward_left', 'forward_right', 'turn_left', 'turn_right')


def snap_to_action(v: float, omega: float, action_set: ActionSet, candidates=None) -> int:
    """
    Index of the action whose ``(v, omega)`` is nearest, each axis scaled by its largest value.

    :param v: [m/s]; :param omega: [rad/s].
    :param candidates: action names allowed (default: all).
    """
    table = np.array(action_set.velocities(), dtype=np.float64)
    scale = np.maximum(np.abs(table).max(axis=0), 1e-9)
    d = (((table - np.array([v, omega])) / scale) ** 2).sum(axis=1)
    if candidates is not None:
        allowed = np.array([name in candidates for name in action_set.names])
        d[~allowed] = np.inf
    return int(np.argmin(d))
