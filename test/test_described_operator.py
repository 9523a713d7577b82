"""
The described operator: a simulated person who answers from what the help request says alone.

Its answers to views a person would answer the same way, that its words are ones the translator
takes, within the drive one answer may ask for, and that it runs wherever an operator is named:
``bench table``, ``demo`` through the ROS graph.
"""

import json
import subprocess
import sys

import pytest

from remove_nav.benchmarks import table
from remove_nav.core.actions import load_action_set
from remove_nav.core.language import Translator
from remove_nav.core.protocol import EMERGENCY_STOP, UNCERTAINTY_ROSE
from remove_sim.described_operator import DescribedOperator
from remove_sim.husky_operator import MAX_TOLD
from remove_sim.operators import make_operator

ENDS = {'ahead': 1.5, 'left': 2.0, 'right': 2.0}


def request(obstacles=(), gaps=(), goal=(10.0, 0.0), reason=UNCERTAINTY_ROSE, stamp=10.0,
            blocked=None):
    """Return a help request as the robot sends it: ``(distance, right, left[, out])``."""
    view = {'frame': 'base_link', 'ends': ENDS, 'min_gap': 0.88, 'blocked': blocked,
            'obstacles': [{'distance': o[0], 'right': o[1], 'left': o[2],
                           'out_of_view': list(o[3]) if len(o) > 3 else []}
                          for o in obstacles],
            'gaps': [{'bearing': g[0], 'width': g[1], 'distance': g[2]} for g in gaps],
            'goal': None if goal is None else {'distance': goal[0], 'bearing': goal[1]}}
    return {'schema': 'remove/help_request/v2', 'stamp': stamp, 'reason': reason,
            'view': view, 'description': '(the same in words)'}


@pytest.fixture(scope='module')
def translator():
    return Translator(load_action_set('husky'))


def steps_of(translator, text):
    translation = translator.translate(text)
    assert translation.status == 'ok', (text, translation)
    return [(s['action'], s['amount']) for s in translation.steps]


def test_it_answers_from_the_request_not_from_where_the_robot_is():
    asked = request([(1.3, 0.4, 2.0, ('left', 'ahead'))])
    here = DescribedOperator(seed=3).reply(asked, (0.0, 0.0, 0.0))
    elsewhere = DescribedOperator(seed=3).reply(asked, (40.0, -7.0, 2.0))
    assert here == elsewhere
    # The ground-truth one is the one who looks at the world.
    assert make_operator('described', obstacles=None, goal=None).reply(asked) == \
        DescribedOperator().reply(asked)


def test_with_nothing_in_the_way_it_faces_the_goal_and_sends_the_robot_on(translator):
    answer = DescribedOperator().reply(request(goal=(8.0, 30.0)))
    assert answer.case == 'clear'
    assert steps_of(translator, answer.text) == [('turn_left', 30), ('forward', MAX_TOLD)]


def test_a_gap_near_the_heading_is_the_way_it_sends_the_robot(translator):
    # A crate on each side, the gap between them 16 degrees to the left.
    answer = DescribedOperator().reply(request(
        [(1.2, 1.4, 2.0, ('left', 'ahead')), (1.4, -0.8, -0.3, ('ahead',))],
        gaps=[(16.2, 1.7, 1.4)], goal=(10.0, 12.0)))
    assert answer.case == 'gap'
    turn, forward = steps_of(translator, answer.text)
    assert turn == ('turn_left', 16) and forward[0] == 'forward' and forward[1] <= MAX_TOLD


def test_past_a_crate_on_its_left_it_turns_right_a_little_not_round_the_world(translator):
    answer = DescribedOperator().reply(request([(1.3, 0.4, 2.0, ('left', 'ahead'))],
                                               goal=(6.3, 17.0)))
    assert answer.case == 'around'
    turn = steps_of(translator, answer.text)[0]
    assert turn[0] == 'turn_right' and turn[1] <= 45


def test_stopped_at_a_long_thing_it_goes_round_the_end_it_was_told_of():
    # Blocked 0.5 m ahead; the thing goes on beyond the view on the right, ends 1.7 m left.
    asked = request([(0.1, -2.0, 1.7, ('right',))], reason=EMERGENCY_STOP,
                    blocked={'way': 'ahead', 'distance': 0.5}, goal=(8.4, -9.0))
    operator = DescribedOperator()
    first = operator.reply(asked)
    assert first.turn_deg > 0, first
    again = operator.reply(dict(asked, stamp=16.0))
    assert again.turn_deg > 0 and again.case != 'back', 'not backing up again and again'


def test_the_way_closed_across_from_afar_is_pushed_through_at_a_stop_looked_along_first():
    across = [(1.3, -2.0, 2.0, ('left', 'right'))]
    assert DescribedOperator().reply(request(across)).case == 'through'
    operator = DescribedOperator()
    stop = dict(request(across, reason=EMERGENCY_STOP), stamp=20.0)
    look = operator.reply(stop)
    assert look.case == 'look' and abs(look.turn_deg) == 90.0
    assert operator.reply(dict(stop, stamp=30.0)).case == 'through', 'still closed: through'
    # Much later it is about something else: it looks first again.
    assert operator.reply(dict(stop, stamp=90.0)).case == 'look'


@pytest.mark.parametrize('seed', range(4))
def test_every_answer_is_words_the_translator_takes_within_one_answers_drive(translator, seed):
    views = [request(), request([(1.3, 0.4, 2.0, ('left', 'ahead'))]),
             request([(1.3, -2.0, 2.0, ('left', 'right'))]),
             request([(0.1, -2.0, 1.7, ('right',))], reason=EMERGENCY_STOP),
             request([(1.2, 1.4, 2.0), (1.4, -0.8, -0.3)], gaps=[(16.2, 1.7, 1.4)]),
             request(goal=None), {'stamp': 1.0, 'reason': UNCERTAINTY_ROSE}]
    operator = DescribedOperator(seed=seed)
    for asked in views:
        answer = operator.reply(asked)
        steps = steps_of(translator, answer.text)
        driven = sum(amount for action, amount in steps if action in ('forward', 'backward'))
        assert 0.5 <= driven <= MAX_TOLD, (answer, steps)


def test_bench_table_with_the_described_operator(tmp_path):
    out = tmp_path / 'table.json'
    report = table.run(['--trials', '1', '--seed', '0', '--scenarios', 'scenario1',
                        '--methods', 'remove', '--operator', 'described', '--free-distance',
                        '0', '--jobs', '1', '--no-figure', '--json', str(out)])
    assert report['operator'] == 'described'
    cell = report['scenarios']['scenario1']['remove']
    assert cell['success_rate'] == 1.0 and cell['collisions'] == 0
    trials = json.loads(out.with_name('table_trials.json').read_text())
    helps = [h for r in trials for h in r['helps']]
    assert helps and all('My goal is' in h['description'] and h['instruction'] for h in helps)


def test_the_described_operator_does_not_speak_in_grounded_phrases(capsys):
    with pytest.raises(SystemExit) as stop:
        table.run(['--operator', 'described', '--phrasing', 'grounded'])
    assert stop.value.code == 2
    assert 'turns and metres' in capsys.readouterr().err


@pytest.mark.slow
def test_demo_with_the_described_operator_through_the_ros_graph(tmp_path):
    """`remove-nav demo --operator described --no-llm --out DIR`, as the issue's check runs it."""
    out = tmp_path / 'run'
    done = subprocess.run([sys.executable, '-m', 'remove_nav', 'demo', '--scenario',
                           'scenario1', '--operator', 'described', '--no-llm', '--out',
                           str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    report = json.loads((out / 'report.json').read_text())
    asked = report['help_requests']
    assert asked and all(h['description'] and h['view']['goal'] for h in asked)
    assert report['outcome'].startswith('goal reached')
