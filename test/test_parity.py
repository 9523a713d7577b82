"""
One loop, three runners: the ROS graph, the benchmarks' runner and the bag replay agree.

The same scenario and seed through the ROS graph in lockstep, through the in-process runner of
the benchmarks and through the offline replay of the graph's bag give the same help requests,
for the same reasons, with the same outcome; and lockstep is deterministic.
"""

import json

import pytest

from remove_nav.commands import demo
from remove_nav.core.actions import load_action_set
from remove_nav.core.language import Translator
from remove_nav.core.monitor import MonitorConfig
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.runners.episode import run_episode
from remove_nav.runners.replay import replay_bag
from remove_sim import HuskyWorld, load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.ros]
TICK = 0.05
CASES = [('scenario1', 4), ('scenario2', 6), ('tree', 3)]


@pytest.fixture(scope='module')
def parts():
    return EnsemblePolicy.load_default(), Translator(load_action_set('husky'))


def live_run(tmp_path, scenario, seed, name='live'):
    out = tmp_path / f'{name}-{scenario}-{seed}'
    summary = demo.run(scenario, seed=seed, out=out, llm=False, quiet=True)
    report = json.loads((out / 'report.json').read_text())
    return out, summary, [(h['t'], h['reason']) for h in report['help_requests']]


@pytest.mark.parametrize('scenario, seed', CASES)
def test_graph_in_process_and_replay_ask_alike(tmp_path, parts, scenario, seed):
    policy, translator = parts
    out, summary, live = live_run(tmp_path, scenario, seed)
    assert live, 'the graph asked for help'

    with HuskyWorld(load_scenario(scenario), seed=seed) as world:
        inproc = run_episode(world, policy, MonitorConfig(), translator, seed=seed)
    got = [(h.time, h.reason) for h in inproc.helps]
    assert [r for _, r in got] == [r for _, r in live]
    assert inproc.reached == summary['reached']
    assert all(abs(a - b) <= 2 * TICK + 1e-6 for (a, _), (b, _) in zip(got, live)), (got, live)

    log, _ = replay_bag(out / 'bag', policy=policy)
    replayed = [(h.t, h.payload['reason']) for h in log.help_requests]
    assert [r for _, r in replayed] == [r for _, r in live]
    assert all(abs(a - b) <= TICK + 1e-6 for (a, _), (b, _) in zip(replayed, live)), \
        (replayed, live)


def test_lockstep_is_deterministic(tmp_path):
    _, first, asked = live_run(tmp_path, 'scenario1', 4, 'first')
    _, second, again = live_run(tmp_path, 'scenario1', 4, 'second')
    assert asked == again and first['sim_time_s'] == second['sim_time_s']
    assert first['exchanges'] == second['exchanges']
