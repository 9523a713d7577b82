"""The grid worlds' policies, their uncertainty, the RE-MOVE loop and ``remove-nav gridworld``."""

import json

import numpy as np
import pytest

from remove_nav.commands import cli
from remove_nav.core.actions import load_action_set
from remove_nav.core.changepoint import ChangepointConfig
from remove_nav.core.changepoint_calibration import baseline_from, calibrate
from remove_nav.core.grid_policies import CnnConfig, CnnEnsembleConfig, CnnEnsemblePolicy, \
    ForestConfig, McDropoutPolicy, RandomForestPolicy
from remove_nav.core.language import Translator
from remove_nav.core.uncertainty import auroc
from remove_nav.runners.gridworld_episode import run_episodes
from remove_nav.runners.gridworld_study import GRID_CHANGEPOINT
from remove_sim import gridworld as gw
from remove_sim.gridworld_observations import Observer

L = 10


@pytest.fixture(scope='module')
def demos():
    return gw.demonstrations(L, 1500, np.random.default_rng(11))


@pytest.fixture(scope='module')
def goal_forest(demos):
    observer = Observer('goal_conditioned')
    policy = RandomForestPolicy(ForestConfig(trees=60, seed=1))
    return policy.fit(observer.batch(demos.maps, demos.cells), demos.actions), observer


def _obstacle_maps(n, seed):
    rng = np.random.default_rng(seed)
    return [gw.obstacle_map(L, rng) for _ in range(n)]


def _near_far(policy, observer, maps):
    near, far = [], []
    for grid_map in maps:
        cells = [c for c in grid_map.free_cells() if c != grid_map.goal]
        values = policy.act(observer.batch([grid_map] * len(cells), cells)).epistemic
        distance = grid_map.obstacle_distance()
        for cell, value in zip(cells, values):
            (near if distance[cell] <= 2 else far).append(value)
    return np.array(near), np.array(far)


def test_the_forests_trees_are_the_ensemble_members(goal_forest, demos):
    policy, observer = goal_forest
    probs = policy.member_probs(observer.batch(demos.maps[:7], demos.cells[:7]))
    assert probs.shape == (7, 60, 4)
    np.testing.assert_allclose(probs.sum(axis=2), 1.0)
    decision = policy.act(observer.batch(demos.maps[:200], demos.cells[:200]))
    assert (decision.epistemic >= 0).all() and (decision.epistemic <= np.log(4) + 1e-9).all()
    assert (decision.actions == demos.actions[:200]).mean() > 0.95, 'it imitates the expert'


def test_goal_conditioned_uncertainty_rises_near_an_unseen_obstacle(goal_forest):
    policy, observer = goal_forest
    near, far = _near_far(policy, observer, _obstacle_maps(8, seed=21))
    assert np.median(near) > 5 * max(np.median(far), 0.01)
    assert auroc(far, near) >= 0.85


def test_global_uncertainty_is_high_far_from_the_obstacle_too(demos):
    observer = Observer('global')
    index = np.flatnonzero(demos.episodes < 800)
    policy = RandomForestPolicy(ForestConfig(trees=60, seed=1)).fit(
        observer.batch([demos.maps[i] for i in index], [demos.cells[i] for i in index]),
        demos.actions[index])
    maps = _obstacle_maps(8, seed=21)
    near, far = _near_far(policy, observer, maps)
    clear = [m.without_obstacles() for m in maps]
    _, far_clear = _near_far(policy, observer, clear)
    assert auroc(far, near) < 0.7, 'near and far look alike'
    assert np.median(far) > 0.8 * np.median(near) and np.median(far) > 0.3
    assert np.median(far) > 1.2 * np.median(far_clear), 'an obstacle anywhere raises it'


def _calibrated(policy, observer, seed=31):
    rng = np.random.default_rng(seed)
    free = run_episodes([gw.training_map(L, rng) for _ in range(150)], policy, observer)
    signals = [e.epistemic for e in free]
    config = baseline_from(signals, ChangepointConfig(**GRID_CHANGEPOINT))
    return calibrate(signals, target_rate=2e-2, config=config)


def test_with_feedback_the_agent_goes_around_without_it_gets_stuck(goal_forest):
    policy, observer = goal_forest
    changepoint = _calibrated(policy, observer)
    maps = _obstacle_maps(6, seed=41)
    translator = Translator(load_action_set('grid'))
    with_feedback = run_episodes(maps, policy, observer, changepoint, translator, seed=3)
    without = run_episodes(maps, policy, observer, changepoint, None, seed=3)
    assert sum(e.reached for e in with_feedback) >= 5
    assert sum(e.reached for e in without) <= 1
    i = next(i for i, (e, w) in enumerate(zip(with_feedback, without))
             if e.reached and not w.reached)
    helped, stuck = with_feedback[i], without[i]
    assert helped.helps and all(h.status == 'ok' and h.instruction for h in helped.helps)
    assert helped.helps[0].obstacle_distance <= 2, 'it asked with the obstacle in view'
    assert 'feedback' in helped.modes
    assert stuck.cells[-1] == stuck.cells[-2], 'without feedback it bumps into the obstacle'
    assert all(h.instruction == '' for h in stuck.helps), 'nobody answered'


def test_the_cnn_members_are_fixed_dropout_masks():
    rng = np.random.default_rng(0)
    demos = gw.demonstrations(L, 30, rng)
    for space, branches in (('goal_conditioned', 'goal_conditioned'), ('global', 'global')):
        observer = Observer(space, visual=True)
        obs = observer.batch(demos.maps, demos.cells)
        config = CnnConfig(width=2, hidden=8, epochs=2, mc_samples=5, seed=0)
        policy = McDropoutPolicy(branches, config, goal_scale=L).fit(obs, demos.actions)
        assert len(policy.losses) == 2 and policy.losses[1] < policy.losses[0]
        probs = policy.member_probs(obs)
        assert probs.shape == (len(demos), 5, 4)
        np.testing.assert_allclose(probs.sum(axis=2), 1.0, atol=1e-9)
        assert probs.std(axis=1).max() > 0, 'the members differ'
        # the same observation gets the same answer in any batch
        one = policy.member_probs({k: v[3:4] for k, v in obs.items()})
        np.testing.assert_allclose(one[0], probs[3], atol=1e-6)


def test_the_cnn_ensemble_disagrees_on_a_view_unlike_the_demonstrations(demos):
    observer = Observer('goal_conditioned', visual=True)
    index = np.flatnonzero(demos.episodes < 150)
    obs = observer.batch([demos.maps[i] for i in index], [demos.cells[i] for i in index])
    config = CnnEnsembleConfig(members=4, epochs=2, width=4, density_scale=1.0)
    policy = CnnEnsemblePolicy('goal_conditioned', config, goal_scale=L).fit(
        obs, demos.actions[index])
    assert len(policy.losses) == 4 and all(m[1] < m[0] for m in policy.losses)
    # The demonstrations' own views: the gate is shut, the members are the trained networks.
    familiar = {k: v[:200] for k, v in obs.items()}
    assert not policy.novelty(familiar).any()
    grid_map = gw.obstacle_map(L, np.random.default_rng(5))
    distance = grid_map.obstacle_distance()
    near = [c for c in grid_map.free_cells() if distance[c] == 1 and c != grid_map.goal]
    far = [c for c in grid_map.free_cells() if distance[c] > 3 and c != grid_map.goal]
    near_e = policy.act(observer.batch([grid_map] * len(near), near)).epistemic
    far_e = policy.act(observer.batch([grid_map] * len(far), far)).epistemic
    assert np.median(near_e) > 0.3 and np.median(near_e) > 3 * np.median(far_e), (near_e, far_e)
    # Without the gate the priors act everywhere and the members learn to cancel them.
    ungated = CnnEnsemblePolicy('goal_conditioned', CnnEnsembleConfig(
        members=2, epochs=1, width=4, density_scale=0.0), goal_scale=L)
    assert ungated.novelty(familiar).all()


def test_bad_training_data_is_refused_with_a_reason():
    with pytest.raises(ValueError, match='one action per observation'):
        RandomForestPolicy(ForestConfig(trees=2)).fit(np.zeros((3, 5)), [0, 1])
    with pytest.raises(ValueError, match='indices 0..3'):
        RandomForestPolicy(ForestConfig(trees=2)).fit(np.zeros((2, 5)), [0, 7])
    with pytest.raises(RuntimeError, match='fit'):
        RandomForestPolicy().member_probs(np.zeros((1, 5)))


TINY = ['--maps', '2', '--train-episodes', '150', '--cnn-train-episodes', '60',
        '--calibration-episodes', '40', '--trees', '10', '--epochs', '1', '--mc-samples', '3',
        '--cnn-width', '2', '--target-rate', '0.1']


def test_the_command_writes_the_results_table_and_figures(tmp_path, capsys):
    path = tmp_path / 'gw.json'
    assert cli.main(['gridworld', *TINY, '--seed', '3', '--json', str(path),
                     '--out', str(tmp_path / 'out')]) == 0
    results = json.loads(path.read_text())['results']
    assert set(results) == {'global', 'goal_conditioned', 'partial_global'}
    for space, models in results.items():
        assert set(models) == {'random_forest', 'cnn_mc_dropout', 'cnn_ensemble'}
        for m in models.values():
            for key in ('auroc', 'success_with_feedback', 'success_without_feedback'):
                assert 0.0 <= m[key] <= 1.0, (space, key)
            assert m['help_requests_per_episode'] >= 0.0
            assert m['median_uncertainty_near'] >= 0.0 and m['median_uncertainty_far'] >= 0.0
    out = tmp_path / 'out'
    for name in ('trajectories', 'uncertainty', 'uncertainty_maps', 'visual'):
        assert (out / f'gridworld_{name}.png').stat().st_size > 10_000, name
    rows = [r for r in (out / 'table.md').read_text().splitlines() if r.startswith('|')]
    assert len(rows) == 2 + 9
    assert '| goal_conditioned | random_forest' in capsys.readouterr().out


@pytest.mark.parametrize('argv, message', [
    (['--maps', '0'], '--maps: must be at least 1'),
    (['--spaces', 'egocentric'], 'choose from global, goal_conditioned, partial_global'),
    (['--target-rate', '2'], 'must be in (0, 1)'),
    (['--train-episodes', '10', '--cnn-train-episodes', '20'], 'cannot exceed'),
])
def test_bad_arguments_give_a_clear_error(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(['gridworld', *argv])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_too_little_calibration_data_is_an_error_not_a_guess(tmp_path, capsys):
    argv = ['gridworld', *TINY, '--models', 'random_forest', '--spaces', 'goal_conditioned',
            '--target-rate', '1e-5', '--out', str(tmp_path), '--no-figures']
    assert cli.main(argv) == 1
    assert 'calibrate needs at least' in capsys.readouterr().err
    assert not (tmp_path / 'results.json').exists()


def test_the_help_says_what_the_study_does(capsys):
    with pytest.raises(SystemExit):
        cli.main(['gridworld', '--help'])
    text = capsys.readouterr().out
    assert 'goal-conditioned' in text and '--maps' in text and '--json' in text
