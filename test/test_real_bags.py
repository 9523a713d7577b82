"""The replay reads real robots' bags as they are: the Neato recordings in ../shared/bags."""

import json
import math

from conftest import REPO
import pytest
from remove_nav.bags.frames import laser_mount
from remove_nav.commands.replay import main as replay_main
from remove_nav.core.protocol import ORIGIN_POLICY
from remove_nav.core.settings import ConfigError
from remove_nav.runners.replay import replay_bag, ReplaySettings

BAGS = REPO.parent / 'shared' / 'bags'
NEATO = ('--robot-length', '0.33', '--robot-width', '0.33')


def bag(name):
    path = BAGS / name
    assert path.is_dir(), f'the real bags are expected beside the repository, in {BAGS}'
    return path


@pytest.mark.parametrize('name', ['wall_follower', 'teleop', 'neato_obstacle_avoider'])
def test_the_backward_laser_is_read_from_tf_static(name):
    mount = laser_mount(bag(name))
    assert (mount.frame, mount.base) == ('base_laser_link', 'base_link')
    assert mount.x == pytest.approx(-0.084) and mount.y == pytest.approx(0.0, abs=1e-9)
    assert abs(abs(mount.yaw) - math.pi) < 1e-6 and not mount.upside_down


def test_a_replay_takes_the_bag_s_mount_and_a_parameter_file_still_wins(tmp_path):
    settings = ReplaySettings.from_params().with_robot(0.33, 0.33)
    log, _ = replay_bag(bag('wall_follower'), settings=settings)
    assert "yaw +180.0 deg in base_link (from the bag's tf_static)" in log.notes[0]
    params = tmp_path / 'params.yaml'
    params.write_text('costmap_builder:\n  ros__parameters:\n    laser_x: 0.1\n')
    log, _ = replay_bag(bag('wall_follower'), settings=ReplaySettings.from_params(params))
    assert log.notes[0].startswith('laser at x +0.100 m') and 'parameter file' in log.notes[0]


def test_a_stop_that_lasts_is_one_entry_with_how_long_it_lasted(tmp_path):
    # Before: 120 "help requests" in 10 s, the same emergency stop on every tick.
    out = tmp_path / 'report'
    assert replay_main([str(bag('wall_follower')), '--out', str(out), *NEATO]) == 0
    requests = json.loads((out / 'report.json').read_text())['help_requests']
    stops = [r for r in requests if r['reason'] == 'emergency stop']
    assert 1 <= len(stops) <= 3, requests
    assert max(r['lasted_s'] for r in stops) > 1.0
    assert 'Lasted' in (out / 'report.md').read_text()


@pytest.mark.parametrize('name', ['wall_follower', 'teleop', 'neato_obstacle_avoider'])
def test_no_stop_is_listed_twice(name):
    settings = ReplaySettings.from_params().with_robot(0.33, 0.33)
    log, _ = replay_bag(bag(name), settings=settings)
    period = 1.0 / settings.loop.control_hz
    stops = [r for r in log.help_requests if r.payload.get('origin') == ORIGIN_POLICY]
    for before, after in zip(stops, stops[1:]):
        end = before.until if before.until is not None else before.t
        assert after.t - end > 1.5 * period, (before.t, before.until, after.t)


def test_a_robot_s_size_must_be_a_size():
    with pytest.raises(ConfigError, match='length must be 0.05 to 10 m'):
        ReplaySettings().with_robot(length=-1.0)
    settings = ReplaySettings().with_robot(length=0.4)
    assert settings.loop.body_half_length == pytest.approx(0.2)
    assert settings.loop.body_half_width == ReplaySettings().loop.body_half_width
