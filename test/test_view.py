"""What a help request says the robot sees, from cost maps of synthetic scans of known things."""

import math

import numpy as np
import pytest

from remove_nav.core import husky
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.view import describe, draw, DRAWING_SIDE, GOAL, OBSTACLE, ROBOT

CONFIG = CostmapConfig()
EDGE_M = 0.15
BEARING_DEG = 10.0


def _scan(segments, beams=1440):
    """Return a 360-degree scan from base_link of line ``segments`` ((x0, y0), (x1, y1)) [m]."""
    angles = -math.pi + np.arange(beams) * (2 * math.pi / beams)
    ranges = np.full(beams, np.inf)
    dx, dy = np.cos(angles), np.sin(angles)
    for (x0, y0), (x1, y1) in segments:
        ex, ey = x1 - x0, y1 - y0
        den = dx * ey - dy * ex
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (x0 * ey - y0 * ex) / den
            u = (x0 * dy - y0 * dx) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        ranges[hit] = np.minimum(ranges[hit], t[hit])
    return ranges, -math.pi, 2 * math.pi / beams


def _box(x0, x1, y0, y1):
    return [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0))]


def _seen(segments, blocked=None):
    builder = CostmapBuilder(CONFIG)
    ranges, angle_min, increment = _scan(segments)
    builder.update(ranges, angle_min, increment, 0.1, 30.0, (0.0, 0.0, 0.0), (5.0, 0.0))
    return describe(builder.obstacle_layer, CONFIG, blocked)


def _wall_with_gap(right, left, x=1.3):
    """Return a wall across the view at ``x`` [m], open from ``right`` to ``left`` [m]."""
    return [((x, -3.0), (x, right)), ((x, left), (x, 3.0))]


def test_a_wall_with_a_gap_gives_both_parts_and_the_gap_where_they_are():
    view = _seen(_wall_with_gap(-0.2, 0.8))
    right, left = view.obstacles if view.obstacles[0].right < 0 else view.obstacles[::-1]
    bumper = 1.3 - husky.HALF_LENGTH
    for part in (right, left):
        assert part.distance == pytest.approx(bumper, abs=EDGE_M)
    assert right.left == pytest.approx(-0.2, abs=EDGE_M)
    assert left.right == pytest.approx(0.8, abs=EDGE_M)
    # The wall runs out of view on both sides: there its edge is the view's.
    assert right.out_of_view == ('right',) and left.out_of_view == ('left',)
    assert right.right == pytest.approx(-view.ends[2]) and left.left == pytest.approx(view.ends[1])
    gap, = view.gaps
    assert gap.width == pytest.approx(1.0, abs=EDGE_M)
    assert gap.bearing == pytest.approx(math.degrees(math.atan2(0.3, 1.3)), abs=BEARING_DEG)
    assert gap.distance == pytest.approx(bumper, abs=EDGE_M)
    text = view.description
    # The words say the numbers checked above.
    assert (f'A gap {gap.width:.1f} m wide opens {gap.bearing:.0f} degrees to the left, '
            f'{gap.distance:.1f} m ahead.') in text, text
    assert f'from {left.right:.1f} m left to 2.0 m left, going on beyond my view to the left' \
        in text, text


def test_two_crates_are_given_apart_with_the_passage_between_them():
    view = _seen(_box(1.2, 1.6, -1.4, -0.5) + _box(1.5, 1.9, 0.6, 1.2))
    near, far = view.obstacles
    assert (near.distance, near.right, near.left) == pytest.approx(
        (1.2 - husky.HALF_LENGTH, -1.4, -0.5), abs=EDGE_M)
    assert (far.distance, far.right, far.left) == pytest.approx(
        (1.5 - husky.HALF_LENGTH, 0.6, 1.2), abs=EDGE_M)
    assert 'left' not in near.out_of_view + far.out_of_view
    gap, = view.gaps
    # The nearest corners: (1.2, -0.5) and (1.5, 0.6).
    assert gap.width == pytest.approx(math.hypot(0.3, 1.1), abs=EDGE_M)
    assert gap.bearing == pytest.approx(math.degrees(math.atan2(0.05, 1.35)), abs=BEARING_DEG)
    payload = view.payload()
    assert payload['gaps'][0]['width'] == pytest.approx(gap.width, abs=0.01)
    assert [o['left'] for o in payload['obstacles']] == pytest.approx([-0.5, 1.2], abs=EDGE_M)
    assert view.description.startswith(
        f'Something {near.distance:.1f} m ahead, from {-near.right:.1f} m right to '
        f'{-near.left:.1f} m right; something else {far.distance:.1f} m ahead'), \
        view.description


def test_nothing_in_view_says_how_far_it_sees():
    view = _seen([((5.0, -1.0), (5.0, 1.0))])       # beyond the map: not in view
    assert view.obstacles == () and view.gaps == ()
    assert view.ends == pytest.approx((2.03125 - husky.HALF_LENGTH, 2.03125, 2.03125))
    assert view.description == ('Nothing in view ahead: clear for 1.5 m ahead and 2.0 m to '
                                'each side.')
    assert view.payload()['obstacles'] == []


@pytest.mark.parametrize('opening', [0.8, 0.6])
def test_a_gap_narrower_than_the_chassis_is_not_given(opening):
    view = _seen(_wall_with_gap(-0.5 * opening, 0.5 * opening))
    assert view.gaps == ()
    assert view.min_gap > 2 * husky.HALF_WIDTH
    assert 'gap' not in view.description.replace('No gap between them', '')
    if len(view.obstacles) == 2:      # 0.8 m: two parts, where they are, but no gap
        right, left = sorted(view.obstacles, key=lambda o: o.right)
        assert (right.left, left.right) == pytest.approx((-0.4, 0.4), abs=EDGE_M)
        assert 'No gap between them is 0.9 m wide' in view.description
    else:                             # 0.6 m: the grown cells join: one wall across
        wall, = view.obstacles
        assert wall.out_of_view == ('left', 'right')


def test_a_stop_says_which_way_is_blocked_and_how_close():
    view = _seen(_box(0.9, 1.3, -0.3, 0.3), blocked='ahead')
    assert view.blocked.way == 'ahead'
    assert view.blocked.distance == pytest.approx(0.9 - husky.HALF_LENGTH, abs=EDGE_M)
    assert view.description.startswith(
        f'Blocked ahead: something {view.blocked.distance:.1f} m from my front bumper. '
        'Something')
    # Nothing in the strip ahead: the nearest thing around the chassis is the one given.
    side = _seen([((-0.4, 0.6), (0.4, 0.6))], blocked='ahead')
    assert side.blocked.way == 'left'
    assert side.blocked.distance == pytest.approx(0.6 - husky.HALF_WIDTH, abs=EDGE_M)
    assert describe(np.zeros((65, 65)), CONFIG).blocked is None


def test_a_layer_of_another_size_is_refused_by_name():
    with pytest.raises(ValueError, match=r'\(65, 65\) obstacle layer'):
        describe(np.zeros((10, 10)), CONFIG)


def test_the_drawing_has_the_robot_in_the_middle_heading_up_left_on_the_left():
    # Something ahead-left (a crate 1.0-1.4 m ahead, 0.3-1.2 m left) and, to the right, a wall
    # leaving a gap between them.
    builder = CostmapBuilder(CONFIG)
    ranges, angle_min, increment = _scan(_box(1.0, 1.4, 0.3, 1.2)
                                         + [((1.2, -0.8), (1.2, -3.0))])
    builder.update(ranges, angle_min, increment, 0.1, 30.0, (0.0, 0.0, 0.0), (5.0, 0.0))
    view = describe(builder.obstacle_layer, CONFIG)
    assert len(view.gaps) == 1
    lines = draw(builder.obstacle_layer, CONFIG, view, goal=(5.0, 0.0))
    *rows, legend = lines
    side = DRAWING_SIDE
    assert len(rows) == side and all(len(row) == side for row in rows)
    middle = side // 2
    assert rows[middle][middle] == ROBOT and sum(row.count(ROBOT) for row in rows) == 1
    step = 2 * 0.5 * CONFIG.size_cells * CONFIG.resolution / side

    def at(x, y):
        return int((0.5 * side * step - x) // step), int((0.5 * side * step - y) // step)

    seen = [(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == OBSTACLE]
    crate = [(r, c) for r, c in seen if c < middle]
    assert crate and all(r < middle for r, c in crate)           # ahead (up) and left
    near_face = at(1.0, 0.75)
    assert any(abs(r - near_face[0]) <= 1 and abs(c - near_face[1]) <= 1 for r, c in crate)
    assert not any(c < middle and r > middle for r, c in seen)    # nothing behind-left
    # The gap's mark where describe() puts it.
    gap = view.gaps[0]
    x = gap.distance + husky.HALF_LENGTH
    row, col = at(x, x * math.tan(math.radians(gap.bearing)))
    assert rows[row][col] == '1' and sum(r.count('1') for r in rows) == 1
    # The goal straight ahead, beyond the map: on the top edge above the robot.
    assert rows[0][middle] == GOAL
    assert 'goal 5.0 m, ahead' in legend and OBSTACLE in legend and ROBOT in legend
    unknown = draw(builder.obstacle_layer, CONFIG, view, unknown_goal='no goal heard')
    assert unknown[-1].endswith('no goal heard; 4.1 m across')
    assert not any(GOAL in row for row in unknown[:-1])
    with pytest.raises(ValueError, match='odd side'):
        draw(builder.obstacle_layer, CONFIG, view, side=32)


def test_the_view_says_where_the_goal_is_from_the_robot():
    from remove_nav.core.view import in_base_link

    # The robot at (2, 1) facing +y (left of odom's x): a goal at (2, 5) is 4 m straight ahead,
    # one at (0, 1) 2 m to its left.
    assert in_base_link((2.0, 5.0), (2.0, 1.0, math.pi / 2)) == pytest.approx((4.0, 0.0))
    assert in_base_link((0.0, 1.0), (2.0, 1.0, math.pi / 2)) == pytest.approx((0.0, 2.0))
    builder = CostmapBuilder(CONFIG)
    ranges, angle_min, increment = _scan(_box(1.5, 2.0, -0.3, 0.3))
    builder.update(ranges, angle_min, increment, 0.1, 30.0, (0.0, 0.0, 0.0), (5.0, 0.0))
    view = describe(builder.obstacle_layer, CONFIG, goal=(3.0, -3.0))
    assert view.payload()['goal'] == {'distance': pytest.approx(4.24, abs=0.01),
                                      'bearing': pytest.approx(-45.0)}
    assert view.description.endswith('My goal is 4.2 m away, 45 degrees to the right.')
    assert describe(builder.obstacle_layer, CONFIG).payload()['goal'] is None
    assert 'goal' not in describe(builder.obstacle_layer, CONFIG).description
