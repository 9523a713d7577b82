"""The RE-MOVE loop in-process: shipped policy, calibrated monitor, scripted operator, parser."""

import math

import numpy as np
import pytest

from remove_nav.core import husky
from remove_nav.core.actions import load_action_set
from remove_nav.core.executor import told_distance
from remove_nav.core.language import Translator
from remove_nav.core.loop import LoopConfig
from remove_nav.core.monitor import MonitorConfig
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.runners.episode import run_episode
from remove_sim import HuskyWorld, load_scenario
from remove_sim.husky_operator import ScriptedOperator

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def parts():
    return (EnsemblePolicy.load_default(), MonitorConfig(),
            Translator(load_action_set('husky')))


@pytest.mark.parametrize('scenario', ['tree', 'scenario3'])
def test_with_feedback_the_robot_asks_and_moves_on_to_the_goal(parts, scenario):
    policy, monitor, translator = parts
    with HuskyWorld(load_scenario(scenario), seed=0) as world:
        result = run_episode(world, policy, monitor, translator, seed=0)
    assert result.reached, result
    assert result.helps and all(h.status == 'ok' for h in result.helps)
    assert result.helps[0].nearest_obstacle < 4.5, 'it asked with the obstacle in view'
    assert 'EXECUTING_FEEDBACK' in result.modes
    # A short answer, and the policy drives on past the obstacle still in view.
    assert len(result.helps) <= 2 and all(h.told_m <= 2.0 for h in result.helps)
    assert result.policy_distance >= 0.6 * result.path_length


def test_without_feedback_it_stops_when_it_asks_and_never_gets_there(parts):
    policy, monitor, _ = parts
    with HuskyWorld(load_scenario('tree'), seed=0) as world:
        result = run_episode(world, policy, monitor, translator=None, seed=0)
    assert not result.reached and not result.collided
    assert len(result.helps) == 1 and result.modes[-1] == 'WAITING_FOR_HELP'


def test_unanswered_with_a_help_timeout_it_moves_on_by_itself(parts):
    policy, monitor, _ = parts
    with HuskyWorld(load_scenario('tree'), seed=0) as world:
        waiting = run_episode(world, policy, monitor, translator=None, seed=0, give_up_s=20.0)
    with HuskyWorld(load_scenario('tree'), seed=0) as world:
        moving_on = run_episode(world, policy, monitor, translator=None, seed=0,
                                config=LoopConfig(help_timeout_s=5.0), give_up_s=20.0)
    first = moving_on.modes.index('WAITING_FOR_HELP')
    assert 'NAVIGATING' in moving_on.modes[first:]
    assert moving_on.path_length > waiting.path_length + 2.0


def test_the_operator_speaks_words_the_translator_takes():
    translator = Translator(load_action_set('husky'))
    for name in ('scenario1', 'scenario2', 'scenario3', 'tree', 'boat'):
        sc = load_scenario(name).sample(1)
        for seed in range(3):
            op = ScriptedOperator(sc.obstacles, (sc.goal.x, sc.goal.y), seed=seed)
            for pose in ((sc.start.x, sc.start.y, sc.start.yaw), (3.0, 0.2, 0.1)):
                answer = op.answer(pose)
                assert answer.case in ('through', 'around', 'clear', 'turn')
                # Words, never action codes.
                assert '_' not in answer.text and '[' not in answer.text
                got = translator.translate(answer.text)
                assert got.status == 'ok', (answer.text, got.error)
                # What a person standing there says: one or two clauses, 2 m at most.
                assert len(got.steps) <= 2, answer.text
                told = told_distance(translator.action_set, got.steps)
                assert told <= 2.0 and told == pytest.approx(answer.told_m), answer.text


def test_a_misjudged_answer_does_not_drive_it_into_the_tree(parts, monkeypatch):
    from remove_sim import husky_operator as operator_module
    policy, monitor, translator = parts
    # A person who misjudges the distance: the tree is 2 m ahead when it asks.
    monkeypatch.setattr(operator_module.ScriptedOperator, 'answer',
                        lambda self, pose: operator_module.Answer('go forward 4 meters',
                                                                  'clear', 'tree', 4.0))
    with HuskyWorld(load_scenario('tree'), seed=3) as world:
        result = run_episode(world, policy, monitor, translator, seed=3, max_helps=1,
                             give_up_s=10.0)
    assert not result.collided
    assert [h.reason for h in result.helps][:2] == ['uncertainty rose', 'emergency stop']


def _in_view(world, pose, half_side=2.03125):
    """Each obstacle's outline in view ahead, in base_link: ``(bumper distance, left, right)``."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    seen = []
    for ob in world.scenario.obstacles:
        outline = ob.footprint()
        corners = np.concatenate([outline, outline[:1]])
        pts = np.concatenate([np.linspace(a, b, max(2, int(np.hypot(*(b - a)) / 0.02) + 1))
                              for a, b in zip(corners[:-1], corners[1:])])
        bx = c * (pts[:, 0] - x) + s * (pts[:, 1] - y)
        by = -s * (pts[:, 0] - x) + c * (pts[:, 1] - y)
        keep = (bx > 0) & (bx < half_side) & (np.abs(by) < half_side)
        if keep.any():
            seen.append((bx[keep].min() - husky.HALF_LENGTH, by[keep].max(), by[keep].min()))
    return seen


def test_the_request_says_what_the_robot_sees_from_its_own_cost_map(parts):
    policy, monitor, _ = parts
    with HuskyWorld(load_scenario('tree'), seed=0) as world:
        result = run_episode(world, policy, monitor, translator=None, seed=0)
        help_, = result.helps
        truth = _in_view(world, help_.pose)
    request = help_.request
    assert request['schema'] == 'remove/help_request/v2'
    assert request['reason'] == 'uncertainty rose' and 'fold' in request['message']
    view = request['view']
    assert request['description'] == help_.description
    assert help_.description.startswith(f'Something {view["obstacles"][0]["distance"]:.1f} m '
                                        'ahead'), help_.description
    # The tree, where the world has it (the view's edges are the cost map's, not the world's).
    (distance, left, right), = truth
    tree, = view['obstacles']
    assert tree['distance'] == pytest.approx(distance, abs=0.15)
    assert tree['left'] == pytest.approx(left, abs=0.15)
    assert tree['right'] == pytest.approx(right, abs=0.15)
    assert view['ends']['ahead'] == pytest.approx(2.03125 - husky.HALF_LENGTH, abs=0.01)
