"""
Geometric checks of grounded plans against a scenario's ground truth, for the grounding cases.

The labelled grounding cases (``test/data/instructions_grounding.yaml``) of ``remove-nav bench
language`` and the tests; the checks: clearance of the chassis from solid obstacles along the
plan, and the end past the obstacle's far side; not exact numbers.
"""

import math
import pathlib
import time
from typing import List, Tuple

import numpy as np
from remove_nav.core import husky
from remove_nav.core.actions import load_action_set
from remove_nav.runners.scene import view_at
from remove_sim.scenario import load_scenario
import yaml

HUSKY = load_action_set('husky')
MIN_CLEARANCE = 0.25
"""[m] the least room a detour leaves between the chassis and a solid obstacle's outline."""


def grounding_cases(data_dir: pathlib.Path) -> List[dict]:
    """Load the labelled grounding cases of ``data_dir``."""
    return yaml.safe_load((pathlib.Path(data_dir) / 'instructions_grounding.yaml').read_text(
    ))['cases']


def poses_along(steps, start=(0.0, 0.0, 0.0), action_set=HUSKY, spacing=0.05):
    """
    Return poses every ``spacing`` metres / ~3 degrees along the steps, first and last included.

    The steps are straight drives and turns in place.
    """
    x, y, yaw = start
    out = [(x, y, yaw)]
    for step in steps:
        action = action_set[step['action']]
        if action.unit == 'deg':
            sign = 1.0 if action.omega > 0 else -1.0
            n = max(1, int(abs(step['amount']) / 3))
            for _ in range(n):
                yaw += sign * math.radians(step['amount']) / n
                out.append((x, y, yaw))
        else:
            sign = 1.0 if action.v > 0 else -1.0
            n = max(1, int(math.ceil(step['amount'] / spacing)))
            for _ in range(n):
                x += sign * step['amount'] / n * math.cos(yaw)
                y += sign * step['amount'] / n * math.sin(yaw)
                out.append((x, y, yaw))
    return np.array(out)


def chassis_outline(pose, n=8):
    """Points around the chassis's rectangle at ``pose``."""
    x, y, yaw = pose
    hl, hw = husky.HALF_LENGTH, husky.HALF_WIDTH
    along = np.linspace(-hl, hl, n)
    across = np.linspace(-hw, hw, n)
    local = np.concatenate([np.stack([along, np.full(n, hw)], 1),
                            np.stack([along, np.full(n, -hw)], 1),
                            np.stack([np.full(n, hl), across], 1),
                            np.stack([np.full(n, -hl), across], 1)])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * local[:, 0] - s * local[:, 1],
                     y + s * local[:, 0] + c * local[:, 1]], 1)


def clearance(poses, obstacles):
    """Return the least distance [m] from the chassis to any of ``obstacles`` along ``poses``."""
    return min(ob.distance_to(px, py) for pose in poses for px, py in chassis_outline(pose)
               for ob in obstacles)


def far_side(obstacle, start):
    """How far along ``start``'s heading the obstacle's outline reaches [m]."""
    x, y, yaw = start
    pts = obstacle.footprint()
    return float(((pts[:, 0] - x) * math.cos(yaw) + (pts[:, 1] - y) * math.sin(yaw)).max())


def rear_along(pose, start):
    """How far along ``start``'s heading the chassis's rearmost point is [m]."""
    x, y, yaw = start
    pts = chassis_outline(pose)
    return float(((pts[:, 0] - x) * math.cos(yaw) + (pts[:, 1] - y) * math.sin(yaw)).min())


def check_case(case, translator) -> Tuple[str, float]:
    """
    Check one case: return ``(why not, seconds)``.

    Why not is '' when the grounded plan does what the case expects; seconds is how long the
    translation took, view given (the grounding's latency).
    """
    scene = load_scenario(case['scene']).sample(case['seed'])
    start = tuple(case['pose'])
    view = view_at(case['scene'], case['seed'], start)
    begin = time.perf_counter()
    got = translator.translate(case['text'], view=view)
    return _why_not(case, got, scene, start), time.perf_counter() - begin


def _why_not(case, got, scene, start) -> str:
    if case['expect'] == 'refuse':
        return '' if got.status == 'rejected' and not got.steps else f'moves: {got.steps}'
    if got.status != 'ok':
        return f'{got.status}: {got.error}'
    poses = poses_along(got.steps, start)
    target = next(ob for ob in scene.obstacles if ob.name == case['target'])
    solid = [ob for ob in scene.obstacles if ob.solid]
    end = poses[-1]
    if rear_along(end, start) < far_side(target, start):
        return f'ends {far_side(target, start) - rear_along(end, start):.2f} m short of past'
    if case['expect'] == 'through':
        if got.through != (len(got.steps) - 1,):
            return f'the drive is not marked through: {got.through}'
        return ''
    room = clearance(poses, solid)
    if room < MIN_CLEARANCE:
        return f'comes within {room:.2f} m of a solid obstacle'
    if case['expect'] == 'around':
        heading = math.atan2(math.sin(end[2] - start[2]), math.cos(end[2] - start[2]))
        if abs(heading) > math.radians(1) and 'turn' not in case['text']:
            return f'ends {math.degrees(heading):.0f} degrees off the heading'
        lateral = -(end[0] - start[0]) * math.sin(start[2]) + (end[1] - start[1]) * math.cos(
            start[2])
        if case.get('side') and (lateral > 0) != (case['side'] == 'left'):
            return f'passes on the wrong side ({lateral:+.2f} m)'
    return ''
