"""
References grounded in the robot's view (issue 16).

As in "drive through it", "go around the tree on the left", "keep going until you are past the
crate".

Three levels: the geometry on hand-made cost maps; the labelled grounding cases of
``test/data/instructions_grounding.yaml`` (scenario, seed and pose, checked against the
scenario's ground truth: clearance and end beyond the obstacle, not exact numbers); and the
plans carried out by the RE-MOVE loop in the PyBullet world from several poses and seeds.
"""

import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from remove_nav.benchmarks.grounding import check_case, clearance, far_side, \
    grounding_cases, poses_along, rear_along
from remove_nav.core import husky
from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.language import Translator
from remove_nav.core.language.grounding import Grounder, View
from remove_nav.core.language.references import find_references
from remove_nav.runners.scene import view_at
from remove_sim.scenario import load_scenario

DATA = pathlib.Path(__file__).parent / 'data'
HUSKY = load_action_set('husky')


@pytest.fixture(scope='module')
def translator():
    return Translator(HUSKY)


def _view(points):
    """Build a view with obstacle points (base_link, metres), marked and grown as a scan's."""
    builder = CostmapBuilder()
    return View(builder.obstacle_layer_from_points(np.asarray(points, float).reshape(-1, 2)),
                builder.config)


def _wall(x, y0, y1):
    return [(x, y) for y in np.arange(y0, y1, 0.03)]


def _arc(cx, cy, radius):
    """Return the near half of a trunk, as a LiDAR at the origin sees it."""
    t = np.linspace(math.pi / 2, 3 * math.pi / 2, 40)
    return [(cx + radius * math.cos(a), cy + radius * math.sin(a)) for a in t]


# ---------------------------------------------------------------- text

@pytest.mark.parametrize('text, kind, side', [
    ('drive through it', 'through', None),
    ('push through the table cloth', 'through', None),
    ('go around the tree on the left', 'around', 'left'),
    ('go left around it', 'around', 'left'),
    ('pass it on the right hand side', 'around', 'right'),
    ('go past the crate', 'around', None),
    ('keep it on your left', 'around', 'right'),
    ('keep going until you are past the table', 'beyond', None),
    ('head towards the door', 'towards', None),
])
def test_references_are_found(text, kind, side):
    _, refs = find_references(text)
    found = [r for r in refs if r is not None]
    assert [(r.kind, r.side) for r in found] == [(kind, side)]


@pytest.mark.parametrize('text', [
    'drive through it for 2 m', 'go straight through the curtain, about 3 meters',
    "don't go around the tree", 'turn to the left', 'go forward 2 m past the crate',
    'turn around', 'go left twice'])
def test_amounts_negations_and_plain_moves_are_not_references(text):
    assert not any(find_references(text)[1])


# ---------------------------------------------------------------- geometry on made-up maps

def test_through_ends_with_the_whole_chassis_past_the_far_side(translator):
    view = _view(_wall(1.5, -2.0, 2.0))
    got = translator.translate('drive through it', view=view)
    assert got.status == 'ok' and got.through == (0,), got.error
    (step,) = got.steps
    hidden = translator.settings.grounding.hidden_depth
    # Near face 1.5 m, the depth the LiDAR cannot see, then the chassis's half length.
    assert step['action'] == 'forward'
    assert step['amount'] - husky.HALF_LENGTH >= 1.5 + hidden
    assert got.message.startswith('I will forward') and '1.5 m ahead' in got.message


def test_a_detour_keeps_the_chassis_off_every_cell_and_returns_to_the_heading(translator):
    points = _arc(1.9, 0.0, 0.5)                             # the near half of a trunk
    view = _view(points)
    grounder = Grounder(HUSKY)
    for side in ('left', 'right'):
        got = translator.translate(f'go around the tree on the {side}', view=view)
        assert got.status == 'ok', got.error
        poses = poses_along(got.steps)
        assert abs(poses[-1][2]) < 1e-6                        # the original heading again
        # Off every grown obstacle cell: the chassis never covers one.
        cells = grounder._points(view, (0.0, 0.0, 0.0))
        cells = cells[cells[:, 4] > 0, :2]                       # the cells seen
        for pose in poses:
            c, s = math.cos(pose[2]), math.sin(pose[2])
            dx, dy = cells[:, 0] - pose[0], cells[:, 1] - pose[1]
            along, across = c * dx + s * dy, -s * dx + c * dy
            assert not ((np.abs(along) <= husky.HALF_LENGTH)
                        & (np.abs(across) <= husky.HALF_WIDTH)).any(), (side, pose)
        assert (poses[-1][1] > 0) == (side == 'left')
        assert poses[-1][0] - husky.HALF_LENGTH > 1.9 + 0.5 - 0.35   # past the trunk


def test_the_side_with_no_room_is_refused_and_the_other_chosen(translator):
    # A trunk ahead with a wall hard against its left.
    view = _view(_arc(1.5, 0.0, 0.5) + _wall(1.2, 0.6, 1.9))
    left = translator.translate('go around the tree on the left', view=view)
    assert left.status == 'rejected' and 'on the left' in left.error and not left.steps
    either = translator.translate('go past the tree', view=view)
    assert either.status == 'ok' and 'right' in either.message
    assert poses_along(either.steps)[-1][1] < 0


def test_nothing_in_view_and_no_view_ask_how_far(translator):
    empty = translator.translate('drive through it', view=_view([]))
    assert empty.status == 'rejected' and 'how far' in empty.error
    blind = translator.translate('go around the tree on the left')
    assert blind.status == 'rejected' and 'How far' in blind.error and not blind.steps
    door = translator.translate('head towards the door', view=_view(_wall(1.5, -2, 2)))
    assert door.status == 'rejected' and 'how far' in door.error


def test_a_thing_behind_what_to_drive_through_is_not_driven_into(translator):
    view = _view(_wall(1.2, -2.0, 2.0) + _wall(1.8, -0.3, 0.3))
    # The far wall's cells are part of the same group when they touch; apart, refused.
    got = translator.translate('drive through it', view=view)
    assert got.status == 'rejected' or got.steps[0]['amount'] - husky.HALF_LENGTH >= 1.8


def test_references_after_a_turn_are_grounded_from_where_the_turn_leaves(translator):
    view = _view(_wall(1.5, -2.0, 2.0))
    straight = translator.translate('drive through it', view=view).steps[0]['amount']
    turned = translator.translate('turn left 30 degrees, then drive through it', view=view)
    assert turned.status == 'ok' and turned.steps[0] == {'action': 'turn_left', 'amount': 30}
    # Across the wall at 30 degrees, the way through is longer.
    assert turned.steps[1]['amount'] > straight
    assert turned.through == (1,)


def test_a_grid_robot_cannot_ground_and_says_so():
    grid = Translator(load_action_set('grid'))
    got = grid.translate('go around the wall on the left', view=_view(_wall(1.5, -2, 2)))
    assert got.status == 'rejected' and got.error


def test_view_from_a_published_map_and_bad_maps():
    config = CostmapConfig()
    builder = CostmapBuilder(config)
    layer = builder.obstacle_layer_from_points(np.array(_wall(1.5, -1, 1)))
    values = (layer * 100).astype(np.int8).reshape(-1)
    view = View.from_occupancy(values.tolist(), 65, 65, config.resolution)
    assert np.array_equal(view.obstacle > 0, layer > 0)
    with pytest.raises(ValueError, match='square'):
        View.from_occupancy([0] * 10, 5, 2, 0.1)


def test_grounding_is_fast_enough():
    """Median well under the 20 ms target on real views (bench language measures it)."""
    import time
    view = view_at('tree', 0, (5.2, 0.0, 0.0))
    translator = Translator(HUSKY)
    times = []
    for _ in range(5):
        start = time.perf_counter()
        translator.translate('go past the tree', view=view)
        times.append(time.perf_counter() - start)
    assert sorted(times)[2] < 0.1      # a generous bound; the benchmark reports the figure


# ---------------------------------------------------------------- labelled cases

def test_labelled_grounding_cases(translator):
    cases = grounding_cases(DATA)
    assert len(cases) >= 20
    misses = [f"{c['scene']} {c['seed']} {c['pose']} {c['text']!r}: {why}"
              for c in cases for why in [check_case(c, translator)[0]] if why]
    refusals = [c for c in cases if c['expect'] == 'refuse']
    missed_refusals = [m for m in misses if 'moves:' in m]
    print(f'\ngrounding: {len(cases) - len(misses)}/{len(cases)} as expected'
          + ''.join(f'\n  miss {m}' for m in misses))
    assert not missed_refusals
    assert len(refusals) >= 4
    assert 1 - len(misses) / len(cases) >= 0.95, '\n'.join(misses)


def test_translate_cli_grounds_in_the_scene():
    cmd = [sys.executable, '-m', 'remove_nav', 'translate', '--no-llm', '--scene', 'tree',
           '--seed', '0', '--pose', '5.2', '0', '0', 'pass the tree on the right']
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['status'] == 'ok' and data['source'] == 'parser'
    assert [s['action'] for s in data['steps']][:3] == ['turn_right', 'forward', 'turn_left']
    bad = subprocess.run(cmd[:6] + ['nowhere'] + cmd[7:], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and 'nowhere' in bad.stderr and 'Traceback' not in bad.stderr
    blind = subprocess.run(cmd[:5] + ['drive through the cloth'], capture_output=True,
                           text=True, timeout=120)
    assert blind.returncode == 1 and 'how far' in json.loads(blind.stdout)['error'].lower()


# ---------------------------------------------------------------- carried out in the simulator

@pytest.fixture(scope='module')
def policy():
    from remove_nav.core.policy import EnsemblePolicy
    return EnsemblePolicy.load_default()


def carry_out(scene, seed, pose, text, policy, translator):
    """
    Ground ``text`` at ``pose`` and carry the steps out until the loop hands back to the policy.

    Place the robot, ground ``text`` in its view there, and let the RE-MOVE loop carry the
    steps out in the PyBullet world (the emergency stop guarding all but through-steps), at
    20 Hz with a 10 Hz LiDAR, until it hands back to the policy.

    :return: ``(world's scenario, translation, poses driven, how it ended, the last tick)``.
    """
    import dataclasses
    from remove_nav.core.loop import HuskyEmbodiment, LoopConfig, RemoveLoop
    from remove_nav.core.protocol import Mode
    from stepping import sensed_layer
    from remove_sim.scenario import Pose2D
    from remove_sim.world import HuskyWorld

    got = translator.translate(text, view=view_at(scene, seed, pose))
    assert got.status == 'ok', got.error
    sc = dataclasses.replace(load_scenario(scene).sample(seed), start=Pose2D(*pose))
    config = LoopConfig()
    loop = RemoveLoop(HuskyEmbodiment(policy, config), config)
    builder = CostmapBuilder(loop.body.costmap)
    with HuskyWorld(sc, seed=seed) as world:
        loop.set_goal(world.goal, 0.0)
        loop.on_sequence(got.steps, 0.0, text, got.through)
        poses, layer, ended = [world.pose()], None, 'time limit'
        for k in range(1200):
            t = world.time
            if k % 2 == 0:
                layer = sensed_layer(world, builder)
            tick = loop.step(t, world.pose(), t, layer, t)
            if tick.mode != Mode.EXECUTING_FEEDBACK:
                ended = f"{tick.mode}: {'; '.join(tr.reason for tr in tick.transitions)}"
                break
            world.step(*(tick.command if tick.command is not None else (0.0, 0.0)), 0.05)
            poses.append(world.pose())
            if world.collided:
                ended = f'collided with {world.collided_with}'
                break
        return world.scenario, got, np.array(poses), ended, tick


@pytest.mark.parametrize('seed, pose', [(0, (5.8, 0.0, 0.0)), (3, (6.1, 0.2, 0.05)),
                                        (6, (5.7, -0.2, -0.08))])
def test_through_the_cloth_in_the_simulator_ends_with_the_robot_past_it(
        seed, pose, policy, translator):
    from remove_nav.core.protocol import Mode
    sc, got, poses, ended, tick = carry_out('scenario2', seed, pose, 'drive through it',
                                            policy, translator)
    cloth = next(ob for ob in sc.obstacles if ob.name == 'table_cloth')
    assert tick.mode == Mode.NAVIGATING, ended             # done, back to the policy
    assert rear_along(poses[-1], pose) > far_side(cloth, pose), (got.steps, poses[-1])


@pytest.mark.parametrize('text, side', [('go around the tree on the left', 'left'),
                                        ('pass the tree on the right', 'right')])
@pytest.mark.parametrize('seed, pose', [(0, (5.2, 0.0, 0.0)), (4, (5.0, 0.2, 0.08)),
                                        (9, (5.4, -0.15, -0.05))])
def test_around_the_tree_in_the_simulator_keeps_clear_and_passes_it(text, side, seed, pose,
                                                                    policy, translator):
    from remove_nav.core.protocol import Mode
    sc, got, poses, ended, tick = carry_out('tree', seed, pose, text, policy, translator)
    tree = next(ob for ob in sc.obstacles if ob.name == 'tree')
    assert tick.mode == Mode.NAVIGATING, ended       # not stopped by the emergency stop
    assert clearance(poses, [tree]) > 0.2
    assert rear_along(poses[-1], pose) > far_side(tree, pose)
    lateral = poses[:, 1] - pose[1]
    assert (lateral.max() if side == 'left' else -lateral.min()) > 0.8
