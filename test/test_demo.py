"""`remove-nav demo`: the live graph end to end, its run folder, and its bag replayed."""

import json
import pathlib
import subprocess
import sys

import pytest

from remove_nav.bags.runlog import RunLog
from remove_nav.commands import demo
from remove_nav.runners.replay import replay_bag

pytestmark = [pytest.mark.slow, pytest.mark.ros]
CONTROL_PERIOD = 0.05


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo') / 'run'
    # The parser alone: the scripted operator's words never need the language model.
    summary = demo.run('tree', seed=0, out=out, llm=False, quiet=True)
    return out, summary


def test_the_demo_reaches_the_goal_after_asking_for_help(run):
    out, summary = run
    assert summary['reached'], summary
    assert summary['help_requests'] >= 1
    accepted = [e for e in summary['exchanges'] if e['status'] == 'accepted']
    assert accepted and all(e['steps'] for e in accepted)
    assert json.loads((out / 'summary.json').read_text())['outcome'] == 'goal reached'


def test_the_run_folder_holds_bag_report_and_plots(run):
    out, summary = run
    assert (out / 'bag' / 'metadata.yaml').is_file()
    report = (out / 'report.md').read_text()
    assert 'goal reached' in report.lower()
    assert summary['exchanges'][0]['instruction'] in report
    for name in ('map.png', 'uncertainty.png', 'costmap_1.png'):
        assert (out / name).stat().st_size > 20_000, name


def test_the_bag_replayed_reproduces_the_help_requests(run):
    out, _ = run

    # The monitor's requests (uncertainty rose). The policy node's own no-progress watchdog
    # also asks, and its 15 s timer is not always reproduced to the tick offline.
    def monitor(log):
        return [h.t for h in log.help_requests if h.payload.get('reason') == 'uncertainty rose']

    live = monitor(RunLog.from_bag(out / 'bag'))
    replayed = monitor(replay_bag(out / 'bag')[0])
    assert len(replayed) == len(live) >= 1
    assert all(abs(a - b) <= CONTROL_PERIOD + 1e-6 for a, b in zip(live, replayed)), \
        (live, replayed)


def test_three_robots_one_person_every_goal_and_no_answer_to_the_wrong_robot(tmp_path):
    """`remove-nav demo --robots 3 --no-llm --out DIR`, as the issue's acceptance runs it."""
    import subprocess
    import sys
    out = tmp_path / 'fleet'
    done = subprocess.run([sys.executable, '-m', 'remove_nav', 'demo', '--robots', '3',
                           '--no-llm', '--out', str(out)], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert 'Traceback' not in done.stderr
    fleet = json.loads((out / 'fleet.json').read_text())
    assert set(fleet['robots']) == {'robot1', 'robot2', 'robot3'}
    for name, robot in fleet['robots'].items():
        assert 'reached' in robot['outcome'], (name, robot)
        assert robot['answers_to_other_robots'] == 0
        assert robot['help_requests'] >= 1
        # Every request waited at least the person's reply delay: one answer at a time.
        assert len(robot['waited_s']) == robot['help_requests']
        assert all(w >= 1.0 - 1e-6 for w in robot['waited_s'])
        assert (out / name / 'bag' / 'metadata.yaml').is_file()
        assert 'goal reached' in (out / name / 'report.md').read_text().lower()
    op = fleet['operator']
    assert op['answers'] == sum(r['help_requests'] for r in fleet['robots'].values())
    assert 0.0 < op['busy_fraction'] < 1.0
    # Someone had to wait for another robot's answer: the person is one.
    assert max(w for r in fleet['robots'].values() for w in r['waited_s']) > 1.5


def test_make_demo_as_typed_ends_with_the_summary_and_no_traceback(tmp_path):
    # Exactly `make demo`: no options at all (the command's own name once reached its
    # parser and it refused to start), the language model loaded, the default run folder.
    done = subprocess.run([str(pathlib.Path(sys.executable).parent / 'remove-nav'), 'demo'],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output[-3000:]
    assert 'Traceback' not in output
    summary = done.stdout[done.stdout.rindex('\nsummary\n'):]
    assert 'outcome               goal reached' in summary
    run_folder = summary.split('run folder')[1].split()[0]
    assert (tmp_path / run_folder / 'report.md').is_file()
