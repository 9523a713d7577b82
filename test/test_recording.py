"""A simulated person's recording of a site reads as a robot's teleop bag does."""

import dataclasses
import math

import numpy as np
import pytest
from remove_nav.bags.frames import laser_mount
from remove_nav.bags.reading import read_messages, topic_counts
from remove_nav.commands.record_drive import main as record_main
from remove_nav.runners.recording import record_site_drive, RecordingSettings
from remove_nav.runners.replay import replay_bag, ReplaySettings
from remove_sim import HuskyWorld, load_scenario


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp('site') / 'bag'
    assert record_main(['--out', str(bag), '--minutes', '1', '--layouts', '2', '--laser',
                        '-0.1', '0', '180', '--twist', '--storage', 'sqlite3']) == 0
    return bag


def test_the_bag_holds_what_a_teleop_recording_holds(recorded):
    counts = topic_counts(recorded)
    assert set(counts) == {'/scan', '/odom', '/cmd_vel', '/tf_static'}
    assert counts['/cmd_vel'][0] == 'geometry_msgs/msg/Twist'
    assert counts['/scan'][1] == 600 and counts['/odom'][1] == 1200
    mount = laser_mount(recorded)
    assert (mount.x, mount.y) == pytest.approx((-0.1, 0.0)) and mount.base == 'base_link'
    assert abs(abs(mount.yaw) - math.pi) < 1e-6


def test_the_expert_reaches_goals_and_never_touches_a_wall(tmp_path):
    summary = record_site_drive(tmp_path / 'bag', RecordingSettings(minutes=1.0, layouts=3,
                                                                    storage='sqlite3'))
    assert summary['collisions'] == 0 and summary['goals'] >= 6
    assert summary['metres'] > 20.0, 'about a walking pace, as a person drives'
    assert [layout['seed'] for layout in summary['layouts']] == [0, 1, 2]


def test_the_scan_is_the_mounted_laser_s():
    # Backwards at the base's centre: the same world, each bearing half a turn round.
    spec = load_scenario('office').sample(2)
    spec = dataclasses.replace(spec, lidar=dataclasses.replace(spec.lidar, noise_std=0.0))
    with HuskyWorld(spec, seed=2) as world:
        ahead = world.scan().ranges
        behind = world.scan((0.0, 0.0, math.pi)).ranges
    shifted = np.roll(ahead, -len(ahead) // 2)
    finite = np.isfinite(shifted) & np.isfinite(behind)
    assert finite.mean() > 0.9
    np.testing.assert_allclose(behind[finite], shifted[finite], atol=1e-3)


def test_the_replay_reads_the_recording_s_own_mount(recorded):
    log, _ = replay_bag(recorded, settings=ReplaySettings.from_params())
    assert log.notes[0].startswith('the laser (laser) at x -0.100 m')
    scans = [msg for _, _, msg in read_messages(recorded, ['/scan'])]
    assert scans[0].header.frame_id == 'laser'


def test_a_scenario_without_a_site_is_refused_in_words(tmp_path, capsys):
    assert record_main(['--out', str(tmp_path / 'bag'), '--scenario', 'tree',
                        '--minutes', '1']) == 2
    assert 'tree is not a site' in capsys.readouterr().err
