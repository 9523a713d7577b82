"""A user's mistake, in any command or node, is one line naming what to fix, and exit status 2."""

import os
import pathlib
import subprocess
import sys

import pytest

BIN = pathlib.Path(sys.executable).parent


def _run(args, timeout=120):
    done = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))
    said = [line for line in done.stderr.splitlines()
            if line.strip() and not line.startswith('pybullet build time')]
    return done.returncode, said, done.stderr


def _remove_nav(*argv):
    return _run([sys.executable, '-m', 'remove_nav', *argv])


def _one_line(rc, said, err, *words):
    assert rc == 2, err
    assert 'Traceback' not in err, err
    mine = [line for line in said if not line.startswith('[')]   # rcl's own log lines aside
    assert len(mine) == 1, said
    for word in words:
        assert word in mine[0], mine[0]


def test_an_unknown_scenario(tmp_path):
    _one_line(*_remove_nav('demo', '--scenario', 'nonexistent', '--no-llm', '--out',
                           str(tmp_path / 'run')), 'nonexistent', 'scenario2')
    _one_line(*_remove_nav('demo', '--robots', '2', '--scenario', 'nonexistent', '--no-llm',
                           '--out', str(tmp_path / 'fleet')), 'nonexistent')
    _one_line(*_remove_nav('calibrate', '--scenarios', 'train', 'nonexistent'), 'nonexistent')


def test_demonstrations_cut_short_or_recorded_differently(tmp_path):
    cut = tmp_path / 'cut.npz'
    cut.write_bytes(b'PK\x03\x04' + bytes(100))
    _one_line(*_remove_nav('train', '--demos', str(cut), '--out', str(tmp_path / 'p.pt')),
              'cut.npz', 'cannot read')


def test_a_scenario_with_a_missing_field(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('name: broken\nstart: {x: 0.0, y: 0.0, yaw: 0.0}\nobstacles: []\n')
    _one_line(*_remove_nav('demo', '--scenario', str(path), '--no-llm', '--out',
                           str(tmp_path / 'run')), str(path), 'goal')


def test_a_missing_bag_an_unknown_action_set_and_a_bad_option(tmp_path):
    _one_line(*_remove_nav('replay', str(tmp_path / 'nowhere')), 'no bag')
    _one_line(*_remove_nav('translate', '--actions', 'nope', 'go forward'), "'nope'", 'husky')
    rc, said, err = _remove_nav('gridworld', '--maps', '0')
    assert rc == 2 and 'Traceback' not in err and '--maps' in said[-1]


@pytest.mark.ros
def test_nodes_with_a_bad_parameter_file_or_value(tmp_path):
    bad_yaml = tmp_path / 'bad.yaml'
    bad_yaml.write_text('/**/costmap_builder:\n  ros__parameters:\n    costmap: [1, 2\n')
    _one_line(*_run([str(BIN / 'costmap_builder'), '--ros-args', '--params-file',
                     str(bad_yaml)]), 'costmap_builder: cannot start', str(bad_yaml))
    _one_line(*_run([str(BIN / 'policy'), '--ros-args', '--params-file',
                     str(tmp_path / 'missing.yaml')]), 'cannot start', 'missing.yaml')
    out_of_range = tmp_path / 'range.yaml'
    out_of_range.write_text('/**/costmap_builder:\n  ros__parameters:\n    costmap:\n'
                            '      resolution: 7.0\n')
    rc, said, err = _run([str(BIN / 'costmap_builder'), '--ros-args', '--params-file',
                          str(out_of_range)])
    assert rc == 2 and 'Traceback' not in err, err
    assert any('cannot start' in line and 'costmap.resolution' in line for line in said), said


def test_a_command_with_no_options_reads_none_but_its_own():
    # `remove-nav translate` alone: its parser must see an empty command line, not the word
    # "translate" again (every command given no options at all once refused to start).
    rc, said, err = _remove_nav('translate')
    assert rc == 2 and 'unrecognized arguments' not in err, err
    assert 'required: text' in said[-1]
