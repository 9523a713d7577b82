"""
`remove-nav bench table` on a tiny run, and clear errors for bad arguments.

The tiny run writes the JSON the acceptance checks read, the markdown and the figure.
"""

import json
import math

import pytest

from remove_nav.benchmarks import table
from remove_sim import load_scenario


def test_a_tiny_run_writes_the_table_the_checks_read(tmp_path, capsys):
    out = tmp_path / 'table.json'
    table.run(['--trials', '1', '--seed', '3', '--scenarios', 'scenario1,scenario3',
               '--free-distance', '10', '--jobs', '1', '--json', str(out)])
    report = json.loads(out.read_text())
    assert set(report['scenarios']) == {'scenario1', 'scenario3'}
    for scenario in report['scenarios'].values():
        assert set(scenario) == set(table.METHODS)
        for cell in scenario.values():
            assert 0.0 <= cell['success_rate'] <= 1.0
            assert cell['trajectory_length'] >= 0.0
            assert isinstance(cell['collisions'], int)
            assert cell['help_requests_per_episode'] >= 0.0
    s3 = report['scenarios']['scenario3']
    assert s3['dwa']['success_rate'] == 0.0, 'the cloth is a wall to DWA'
    assert s3['remove']['success_rate'] == 1.0, 'told to go through, RE-MOVE gets there'
    assert s3['remove_no_feedback']['success_rate'] == 0.0
    assert s3['remove']['help_requests_per_episode'] >= 1.0
    # Who drove: the policy most of the way, the answers short.
    for name, scenario in report['scenarios'].items():
        cell = scenario['remove']
        assert 0.6 <= cell['policy_distance_fraction'] <= 1.0, (name, cell)
        assert 0.0 < cell['told_distance_m'] <= 2.0 * cell['help_requests_per_episode']
        assert cell['most_told_in_one_answer_m'] <= 2.0
    trials = json.loads(out.with_name('table_trials.json').read_text())
    assert all(h['instruction'] for r in trials if r['method'] == 'remove' for h in r['helps'])
    free = report['free_driving']
    assert free['distance_m'] >= 10.0 and report['false_help_per_100m'] >= 0.0
    assert 'scenario' not in free, 'open ground unless --free-scenario says otherwise'
    md = out.with_suffix('.md').read_text()
    assert '| success % | DWA |' in md and '(0)' in md, 'the paper beside ours'
    assert out.with_suffix('.png').stat().st_size > 10_000
    assert 'traj. length' in capsys.readouterr().out


def test_a_false_request_is_one_with_nothing_within_2_m_ahead():
    sc = load_scenario('scenario1').sample(None)
    # The nearest crate corner is at (3.5, 0.7); the bumper is 0.5 m ahead of base_link.
    # Facing back, nothing is ahead.
    assert table.obstacle_ahead(sc.obstacles, (0.0, 0.0, 0.0)) == pytest.approx(
        math.hypot(3.5, 0.7) - 0.5, abs=0.01)
    assert table.obstacle_ahead(sc.obstacles, (1.5, 0.0, 0.0)) == pytest.approx(
        math.hypot(2.0, 0.7) - 0.5, abs=0.01)
    assert table.obstacle_ahead(sc.obstacles, (0.0, 0.0, 3.1416)) == float('inf')


@pytest.mark.parametrize('argv, message', [
    (['--trials', '0'], '--trials must be at least 1'),
    (['--scenarios', 'scenario9'], 'unknown scenario scenario9'),
    (['--methods', 'nav2'], 'unknown method nav2'),
    (['--free-scenario', 'moon'], 'unknown scenario moon'),
    (['--ros', '--params-file', 'x.yaml'], '--params-file runs in-process only'),
])
def test_bad_arguments_say_what_is_wrong(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        table.run(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.slow
def test_free_scenario_drives_the_obstacle_free_part_in_its_layouts(tmp_path, monkeypatch):
    driven = []
    run_trial = table.run_trial

    def spy(task):
        record = run_trial(task)
        driven.append((task, record))
        return record

    monkeypatch.setattr(table, 'run_trial', spy)
    out = tmp_path / 'table.json'
    table.run(['--trials', '1', '--scenarios', 'office_blocked', '--methods', 'remove',
               '--free-scenario', 'office', '--free-distance', '10', '--jobs', '1',
               '--no-figure', '--json', str(out)])
    report = json.loads(out.read_text())
    free = [record for task, record in driven if task.seed >= table.FREE_SEED]
    assert free and all(r['scenario'] == 'office' for r in free)
    assert [r['scenario'] for _, r in driven if r not in free] == ['office_blocked']
    summary = report['free_driving']
    assert summary['scenario'] == 'office'
    # Every request in the obstacle-free sites counts as false, walls within 2 m or not.
    helps = [h for r in free for h in r['helps']]
    distance = sum(r['path_length'] for r in free)
    assert summary['help_requests'] == len(helps)
    assert summary['distance_m'] == pytest.approx(distance, abs=0.1)
    assert report['false_help_per_100m'] == pytest.approx(100.0 * len(helps) / distance)
    cell = report['scenarios']['office_blocked']['remove']
    assert 0.0 <= cell['asked_before_contact'] <= 1.0
    md = out.with_suffix('.md').read_text()
    assert '### Obstacle-free driving in office layouts' in md
    assert '| office_blocked | RE-MOVE |' in md and 'success % | DWA' not in md


@pytest.mark.slow
def test_the_same_trials_run_through_the_ros_graph(tmp_path):
    out = tmp_path / 'table.json'
    table.run(['--ros', '--trials', '1', '--scenarios', 'scenario3', '--methods', 'dwa,remove',
               '--free-distance', '0', '--give-up', '8', '--no-figure', '--json', str(out)])
    report = json.loads(out.read_text())
    assert report['mode'] == 'ros'
    s3 = report['scenarios']['scenario3']
    assert s3['dwa']['success_rate'] == 0.0 and s3['dwa']['collisions'] == 0
    assert s3['remove']['success_rate'] == 1.0
    assert 1 <= s3['remove']['help_requests_per_episode'] <= 3
    trials = json.loads((tmp_path / 'table_trials.json').read_text())
    assert all(t['ros'] for t in trials)
    asked = [h for t in trials if t['method'] == 'remove' for h in t['helps']]
    assert all(h['status'] == 'ok' and h['instruction'] for h in asked), asked


def test_a_parameter_file_s_policy_is_the_one_that_drives(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('policy:\n  ros__parameters:\n    model_path: ' + str(tmp_path / 'none.pt')
                      + '\n')
    with pytest.raises(FileNotFoundError, match='no policy file at .*none.pt'):
        table.run(['--trials', '1', '--scenarios', 'scenario1', '--methods', 'remove',
                   '--free-distance', '0', '--no-figure', '--jobs', '1',
                   '--json', str(tmp_path / 't.json'), '--params-file', str(params)])
