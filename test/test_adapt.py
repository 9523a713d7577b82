"""``remove-nav adapt``: a policy and a calibrated monitor from bags of ordinary driving."""

import importlib
import json
import math

from bagutil import write_drive_bag
from conftest import REPO
import pytest
from remove_nav.bags.reading import odometry_pose, read_messages
from remove_nav.commands.cli import main as cli_main
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.core.settings import flat_fields
from remove_nav.runners.recording import record_site_drive, RecordingSettings
from remove_nav.runners.replay import ReplaySettings
from test_params_yaml import NODE_SETTINGS
import yaml

BAGS = REPO.parent / 'shared' / 'bags'


def _blocks(path):
    data = yaml.safe_load(path.read_text())
    return {key.split('/')[-1]: value['ros__parameters'] for key, value in data.items()}


def _keys(mapping, prefix=''):
    for key, value in mapping.items():
        if isinstance(value, dict):
            yield from _keys(value, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}'


def _odometry_path(bag):
    xy = [odometry_pose(m)[:2] for _, _, m in read_messages(bag, ['odom'])]
    return sum(math.dist(a, b) for a, b in zip(xy, xy[1:]))


def _check_params_file(path):
    """Apply test_params_yaml's checks: every node's block, its exact keys, valid values."""
    blocks = _blocks(path)
    assert sorted(blocks) == sorted(NODE_SETTINGS)
    for node, (module, name) in NODE_SETTINGS.items():
        cls = getattr(importlib.import_module(module), name)
        block = dict(blocks[node])
        block.pop('use_sim_time', None)
        assert set(_keys(block)) == {n for n, _, _ in flat_fields(cls)}, node
        cls.from_mapping(block, f'{path}:{node}')
    return blocks


@pytest.fixture(scope='module')
def site_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('adapt') / 'drive'
    summary = record_site_drive(path, RecordingSettings(minutes=2, layouts=2,
                                                        storage='sqlite3'))
    return path, summary


@pytest.mark.slow
def test_a_recorded_drive_becomes_a_policy_and_a_params_file(site_bag, tmp_path, capsys):
    bag, recorded = site_bag
    out = tmp_path / 'site'
    assert cli_main(['adapt', str(bag), '--out', str(out), '--epochs', '2']) == 0
    assert {p.name for p in out.iterdir()} >= {'policy.pt', 'remove_nav.yaml', 'adapt.json',
                                               'report.md'}
    result = json.loads((out / 'adapt.json').read_text())
    for key in ('train_m', 'held_out_m'):
        assert isinstance(result[key], float) and result[key] > 0.0
    for key in ('shipped', 'adapted'):
        assert isinstance(result['asks_per_100m'][key], float)
    driven = result['train_m'] + result['held_out_m']
    assert driven == pytest.approx(_odometry_path(bag), rel=0.01)
    assert driven == pytest.approx(recorded['metres'], rel=0.15)
    # The last 30 % of the time is held out: roughly 30 % of the path at a steady pace.
    assert 0.15 < result['held_out_m'] / driven < 0.45
    settings = ReplaySettings.from_params(out / 'remove_nav.yaml')
    assert settings.model_path == str((out / 'policy.pt').resolve())
    assert settings.laser_pose == pytest.approx((0.1, 0.0, 0.0))
    assert settings.changepoint.threshold >= 0.8
    assert settings.changepoint.baseline == pytest.approx(result['monitor']['baseline'],
                                                          rel=1e-3)
    blocks = _check_params_file(out / 'remove_nav.yaml')
    assert blocks['policy']['model_path'] == str((out / 'policy.pt').resolve())
    policy = EnsemblePolicy.load(blocks['policy']['model_path'])
    assert policy.action_names == EnsemblePolicy.load_default().action_names
    assert 'per 100 m' in (out / 'report.md').read_text()
    assert 'help requests per 100 m held out' in capsys.readouterr().out


@pytest.mark.slow
def test_the_real_neato_bags_adapt_with_their_mount_and_size(tmp_path):
    assert BAGS.is_dir(), f'the real bags are expected beside the repository, in {BAGS}'
    bags = sorted(str(p) for p in BAGS.iterdir() if p.is_dir())
    assert len(bags) == 3
    out = tmp_path / 'neato'
    assert cli_main(['adapt', *bags, '--out', str(out), '--robot-length', '0.33',
                     '--robot-width', '0.33', '--epochs', '2']) == 0
    blocks = _check_params_file(out / 'remove_nav.yaml')
    assert blocks['costmap_builder']['laser_yaw'] == pytest.approx(math.pi, abs=1e-5)
    assert blocks['costmap_builder']['laser_x'] == pytest.approx(-0.084)
    for node in ('policy', 'uncertainty_monitor'):       # the stop, and what requests say
        assert blocks[node]['body_half_width'] == pytest.approx(0.165)
        assert blocks[node]['body_half_length'] == pytest.approx(0.165)
    result = json.loads((out / 'adapt.json').read_text())
    driven = result['train_m'] + result['held_out_m']
    assert driven == pytest.approx(1.26 + 1.18 + 6.37, rel=0.1)
    # So little held-out driving cannot show the default rate; the report says so.
    assert result['calibration']['rate_used'] > result['calibration']['target_rate']
    assert 'cannot show' in (out / 'report.md').read_text()


def test_a_bag_without_commands_is_refused_in_one_line(tmp_path, capsys):
    bag = tmp_path / 'no_cmd'
    write_drive_bag(bag, seconds=2.0, topics={'cmd_vel': 'joystick'})
    assert cli_main(['adapt', str(bag), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no messages on 'cmd_vel'" in err
    assert not (tmp_path / 'out').exists()


def test_a_folder_that_is_not_a_bag_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / 'photos').mkdir()
    assert cli_main(['adapt', str(tmp_path / 'photos'), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'is not a rosbag2' in err
