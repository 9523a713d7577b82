"""
The ensemble policy on a toy version of the real task.

Cost maps from the real builder, an expert that turns toward the goal, novel obstacles only at
test time.
"""

import contextlib
import json
import math
import pathlib
import pickle

import numpy as np
import pytest
from remove_nav import __version__
from remove_nav.core import checkpoint, policy as policy_module
from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import CostmapBuilder, CostmapConfig
from remove_nav.core.features import PCAFeaturizer
from remove_nav.core.policy import EnsemblePolicy, PolicyConfig, PolicyFileError
from remove_nav.core.settings import ConfigError
from remove_nav.core.training import calibration_summary, train_policy
from remove_nav.core.uncertainty import decompose
import torch

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # only a speed-up: two BLAS threads thrash on a shared 2-core machine
    def threadpool_limits(limits):
        return contextlib.nullcontext()

torch.set_num_threads(1)

BEAMS = 90
INCREMENT = 2 * math.pi / BEAMS
ANGLES = -math.pi + INCREMENT * np.arange(BEAMS)
EPISODE_LENGTH = 20
TOY = PolicyConfig(members=5, components=8, hidden_width=32, epochs=15, batch_size=128,
                   learning_rate=3e-3, seed=3)


@pytest.fixture(scope='module', autouse=True)
def one_blas_thread():
    with threadpool_limits(1):
        yield


@pytest.fixture(scope='module')
def husky():
    return load_action_set('husky')


@pytest.fixture(scope='module')
def builder():
    # A small map keeps the test fast; the layout is the real one.
    return CostmapBuilder(CostmapConfig(size_cells=21, resolution=0.2, obstacle_weight=10.0,
                                        distance_weight=0.05))


def expert(bearing, rng, ambiguous_behind=False):
    """Turn toward the goal; with ``ambiguous_behind``, either way round when it is behind."""
    if ambiguous_behind and abs(bearing) > 2.6:
        return 'turn_left' if rng.random() < 0.5 else 'turn_right'
    if bearing > 1.2:
        return 'turn_left'
    if bearing > 0.3:
        return 'forward_left'
    if bearing < -1.2:
        return 'turn_right'
    if bearing < -0.3:
        return 'forward_right'
    return 'forward'


def demonstrations(builder, rng, n, obstacle=False, ambiguous_behind=False, bearings=None):
    """Return ``(maps (n, L, L), goal distances (n,), action names (n,), bearings (n,))``."""
    maps, distances, actions = [], [], []
    if bearings is None:
        bearings = rng.uniform(-math.pi, math.pi, size=n)
    for bearing in bearings:
        distance = rng.uniform(2.0, 20.0)
        ranges = np.full(BEAMS, np.inf)
        if obstacle:
            ranges[np.abs(ANGLES) < 0.35] = rng.uniform(0.8, 1.6)
        goal = (distance * math.cos(bearing), distance * math.sin(bearing))
        maps.append(builder.update(ranges, -math.pi, INCREMENT, 0.1, 10.0, (0.0, 0.0, 0.0),
                                   goal))
        distances.append(distance)
        actions.append(expert(bearing, rng, ambiguous_behind))
    return np.stack(maps), np.array(distances, dtype=np.float32), np.array(actions), bearings


@pytest.fixture(scope='module')
def trained(builder, husky):
    rng = np.random.default_rng(0)
    maps, distances, actions, _ = demonstrations(builder, rng, 1500)
    episodes = np.repeat(np.arange(1500 // EPISODE_LENGTH), EPISODE_LENGTH)
    epochs_seen = []
    policy, report = train_policy(
        maps, distances, actions, husky, TOY, episode_ids=episodes,
        progress=lambda epoch, total, info: epochs_seen.append((epoch, total, info['loss'])),
        manifest={'dataset': {'kind': 'toy', 'samples': 1500}, 'created': 'test'})
    return policy, report, epochs_seen


@pytest.fixture(scope='module')
def held_out(builder, trained):
    policy = trained[0]
    rng = np.random.default_rng(1)
    free_maps, free_d, _, _ = demonstrations(builder, rng, 200)
    novel_maps, novel_d, _, _ = demonstrations(builder, rng, 200, obstacle=True)
    return (policy.featurize_batch(free_maps, free_d),
            policy.featurize_batch(novel_maps, novel_d))


def test_training_learns_the_toy_task(trained):
    _, report, _ = trained
    assert report.split == 'episode'
    assert report.ensemble_val_accuracy > 0.95
    assert min(report.member_val_accuracy) > 0.9
    assert len(report.member_val_accuracy) == TOY.members
    assert report.loss_history[-1] < 0.5 * report.loss_history[0]


def test_validation_holds_out_whole_episodes(trained):
    _, report, _ = trained
    assert report.train_episodes + report.val_episodes == 1500 // EPISODE_LENGTH
    assert report.n_val == report.val_episodes * EPISODE_LENGTH
    assert report.n_train + report.n_val == 1500
    assert sum(report.action_counts.values()) == report.n_train
    assert report.action_counts['backward'] == 0


def test_progress_callback_sees_every_epoch(trained):
    _, report, epochs_seen = trained
    assert [(e, t) for e, t, _ in epochs_seen] == [(e, TOY.epochs)
                                                   for e in range(1, TOY.epochs + 1)]
    assert [loss for _, _, loss in epochs_seen] == pytest.approx(list(report.loss_history))


def test_members_disagree_on_novel_obstacles_not_on_familiar_views(trained, held_out):
    policy, report, _ = trained
    summary = calibration_summary(policy, *held_out)
    assert summary['auroc'] > 0.9
    assert summary['ratio_of_medians'] > 5.0
    assert summary['novel_median_epistemic'] > summary['free_p95_epistemic']
    assert report.val_epistemic_median < 0.05
    assert summary['n_free'] == summary['n_novel'] == 200


def test_act_returns_an_action_and_member_probabilities(trained, builder, husky):
    policy = trained[0]
    ranges = np.full(BEAMS, np.inf)
    grid = builder.update(ranges, -math.pi, INCREMENT, 0.1, 10.0, (2.0, 1.0, 0.5),
                          (12.0, 1.0))
    obs = policy.featurize(grid, math.hypot(10.0, 0.0))
    assert obs.shape == (TOY.components + 1,) and obs.dtype == np.float32
    out = policy.act(obs)
    assert out.action in husky.names
    assert out.action == husky.names[out.index]
    assert out.probs.shape == (TOY.members, len(husky))
    assert out.probs.sum(axis=1) == pytest.approx(np.ones(TOY.members))
    assert (out.epistemic, out.aleatoric, out.total) == pytest.approx(decompose(out.probs))
    assert out.index == int(np.argmax(out.probs.mean(axis=0)))
    # Goal 0.5 rad to the right of the heading: the expert would steer right.
    assert out.action == 'forward_right'


def test_act_and_the_batched_torch_path_agree(trained, held_out):
    policy = trained[0]
    obs = np.concatenate([held_out[0][:20], held_out[1][:20]])
    batch = policy.predict(obs)
    for i, o in enumerate(obs):
        out = policy.act(o)
        assert out.probs == pytest.approx(batch.probs[i], abs=1e-5)
        assert out.index == batch.indices[i]
        assert out.epistemic == pytest.approx(batch.epistemic[i], abs=1e-5)


def test_act_refuses_bad_observations(trained):
    policy = trained[0]
    with pytest.raises(ValueError, match=r'shape \(9,\)'):
        policy.act(np.zeros(5, dtype=np.float32))
    bad = np.zeros(9, dtype=np.float32)
    bad[3] = np.nan
    with pytest.raises(ValueError, match='non-finite'):
        policy.act(bad)


def test_several_fine_actions_are_aleatoric_not_epistemic(builder, husky):
    rng = np.random.default_rng(5)
    maps, distances, actions, _ = demonstrations(builder, rng, 1000, ambiguous_behind=True)
    config = PolicyConfig(members=5, components=8, hidden_width=32, epochs=12, batch_size=128,
                          learning_rate=3e-3, seed=11, val_fraction=0.0)
    policy, report = train_policy(maps, distances, actions, husky, config)
    assert report.split == 'none' and report.member_val_accuracy is None
    behind = rng.uniform(2.8, 3.1, size=100) * rng.choice([-1.0, 1.0], size=100)
    maps, distances, _, _ = demonstrations(builder, rng, 100, bearings=behind)
    pred = policy.predict(policy.featurize_batch(maps, distances))
    # Either turn is right: the members learn the same 50/50, so entropy is high, MI low.
    assert np.median(pred.aleatoric) > 0.5 * math.log(2)
    assert np.median(pred.epistemic) < 0.2 * np.median(pred.aleatoric)


def test_save_and_load_round_trip(trained, held_out, tmp_path):
    policy = trained[0]
    path = policy.save(tmp_path / 'policy.pt', manifest={'created': '2026-01-01T00:00:00Z'})
    loaded = EnsemblePolicy.load(path)
    obs = np.concatenate([held_out[0][:10], held_out[1][:10]])
    for o in obs:
        a, b = policy.act(o), loaded.act(o)
        assert a.action == b.action
        np.testing.assert_array_equal(a.probs, b.probs)
        assert a.epistemic == b.epistemic
    assert loaded.config == policy.config
    assert loaded.action_set == policy.action_set
    assert loaded.featurizer.map_shape == policy.featurizer.map_shape
    manifest = loaded.manifest
    assert manifest['package_version'] == __version__
    assert manifest['created'] == '2026-01-01T00:00:00Z'
    assert manifest['dataset'] == {'kind': 'toy', 'samples': 1500}
    assert manifest['seeds']['members'] == [3, 4, 5, 6, 7]
    assert manifest['training']['member_val_accuracy'] == list(
        trained[1].member_val_accuracy)
    assert set(checkpoint.MANIFEST_KEYS) <= set(manifest)
    assert not list(tmp_path.glob('*.tmp'))


def test_the_file_is_plain_tensors_and_values(trained, tmp_path):
    path = trained[0].save(tmp_path / 'policy.pt')
    data = torch.load(path, map_location='cpu', weights_only=True)
    assert set(checkpoint.REQUIRED_KEYS) <= set(data)
    assert data['format'] == 'remove_nav/policy' and data['format_version'] == 1
    assert data['action_set']['actions']['forward']['v'] == 0.8
    assert data['architecture'] == {'members': 5, 'input_dim': 9, 'hidden': [32, 32],
                                    'output_dim': 7, 'prior_scale': 3.0}
    assert data['state_dict']['prior_weight_0'].shape == (5, 9, 32)
    assert data['state_dict']['weights.0'].shape == (5, 9, 32)
    assert isinstance(data['featurizer']['components'], torch.Tensor)
    assert path.stat().st_size < 1_000_000


def _expect_file_error(path, *fragments):
    with pytest.raises(PolicyFileError) as info:
        EnsemblePolicy.load(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message
    return message


def test_a_text_file_is_not_a_policy(tmp_path):
    path = tmp_path / 'notes.pt'
    path.write_text('hello, I am not a policy\n')
    _expect_file_error(path, 'not a remove_nav policy file', 'not a torch file')
    path.write_bytes(b'')
    _expect_file_error(path, 'not a remove_nav policy file', 'empty')


def test_a_truncated_policy_file_is_reported_corrupt(trained, tmp_path):
    path = trained[0].save(tmp_path / 'policy.pt')
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    _expect_file_error(path, 'not a remove_nav policy file', 'corrupt or truncated')


def test_other_torch_files_are_not_policies(tmp_path):
    path = tmp_path / 'random.pt'
    torch.save({'weight': torch.randn(3, 3)}, path)
    _expect_file_error(path, 'not a remove_nav policy file', 'format', "['weight']")
    torch.save(torch.randn(3), path)
    _expect_file_error(path, 'not a remove_nav policy file', 'Tensor')


class _Arbitrary:
    """Unpickling this touches a marker file: proof that loading ran code from the file."""

    marker = None

    def __reduce__(self):
        return (pathlib.Path.touch, (self.marker,))


def test_a_pickle_with_code_is_refused_without_running_it(tmp_path):
    path = tmp_path / 'evil.pt'
    _Arbitrary.marker = tmp_path / 'code_ran'
    torch.save({'format': 'remove_nav/policy', 'x': _Arbitrary()}, path)
    _expect_file_error(path, 'not a remove_nav policy file', 'weights_only')
    path.write_bytes(pickle.dumps(_Arbitrary()))
    _expect_file_error(path, 'not a remove_nav policy file')
    assert not _Arbitrary.marker.exists()


def test_missing_keys_are_named(trained, tmp_path):
    data = trained[0].to_checkpoint()
    del data['featurizer'], data['manifest']
    path = tmp_path / 'partial.pt'
    torch.save(data, path)
    _expect_file_error(path, "missing key(s) ['featurizer', 'manifest']")


def test_inconsistent_or_newer_files_are_refused(trained, tmp_path):
    path = tmp_path / 'bad.pt'
    data = trained[0].to_checkpoint()
    data['format_version'] = 99
    torch.save(data, path)
    _expect_file_error(path, 'format version 99', 'upgrade')
    data = trained[0].to_checkpoint()
    data['state_dict']['weights.0'] = torch.zeros(5, 4, 32)
    torch.save(data, path)
    _expect_file_error(path, 'architecture/state_dict', 'weights.0')
    data = trained[0].to_checkpoint()
    data['state_dict']['weights.1'] = data['state_dict']['weights.1'] * float('nan')
    torch.save(data, path)
    _expect_file_error(path, 'NaN')
    data = trained[0].to_checkpoint()
    data['config']['members'] = 0
    torch.save(data, path)
    _expect_file_error(path, 'config', 'members')


def test_a_missing_file_and_a_missing_default_say_what_to_do(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match='no policy file'):
        EnsemblePolicy.load(tmp_path / 'nope.pt')
    monkeypatch.setattr(policy_module, 'DEFAULT_MODEL', tmp_path / 'husky_policy.pt')
    with pytest.raises(FileNotFoundError) as info:
        EnsemblePolicy.load_default()
    assert 'remove-nav collect' in str(info.value) and 'remove-nav train' in str(info.value)
    assert 'husky_policy.pt' in str(info.value)


def test_load_default_loads_the_default_file(trained, tmp_path, monkeypatch):
    path = trained[0].save(tmp_path / 'husky_policy.pt')
    monkeypatch.setattr(policy_module, 'DEFAULT_MODEL', path)
    assert EnsemblePolicy.load_default().members == TOY.members


def test_training_is_reproducible_and_members_differ(builder, husky):
    rng = np.random.default_rng(2)
    maps, distances, actions, _ = demonstrations(builder, rng, 200)
    episodes = np.repeat(np.arange(10), 20)
    config = PolicyConfig(members=3, components=4, hidden_width=8, epochs=2, batch_size=64)
    a, report_a = train_policy(maps, distances, actions, husky, config, episodes)
    b, report_b = train_policy(maps, distances, actions, husky, config, episodes)
    for wa, wb in zip(a.network.state_dict().values(), b.network.state_dict().values()):
        assert torch.equal(wa, wb)
    assert report_a == report_b
    w = a.network.weights[0]
    assert not torch.equal(w[0], w[1])


def test_each_member_trains_as_if_alone(builder, husky):
    # Member m of an ensemble seeded s is the single member seeded s + m: same bootstrap
    # sample, same initial weights, same updates, so adding members never changes the others.
    rng = np.random.default_rng(8)
    maps, distances, actions, _ = demonstrations(builder, rng, 200)
    common = {'components': 4, 'hidden_width': 8, 'epochs': 3, 'batch_size': 64,
              'val_fraction': 0.0}
    ensemble, _ = train_policy(maps, distances, actions, husky,
                               PolicyConfig(members=3, seed=10, **common))
    alone, _ = train_policy(maps, distances, actions, husky,
                            PolicyConfig(members=1, seed=12, **common))
    for w_ensemble, w_alone in zip(ensemble.network.weights, alone.network.weights):
        np.testing.assert_allclose(w_ensemble[2].detach().numpy(), w_alone[0].detach().numpy(),
                                   atol=1e-5)


def test_progress_bar_option_runs(builder, husky, capsys):
    rng = np.random.default_rng(4)
    maps, distances, actions, _ = demonstrations(builder, rng, 100)
    config = PolicyConfig(members=2, components=4, hidden_width=8, epochs=2, val_fraction=0.0)
    train_policy(maps, distances, actions, husky, config, progress=True)
    assert 'training 2 members' in capsys.readouterr().err


def test_training_input_is_checked(builder, husky):
    rng = np.random.default_rng(6)
    maps, distances, actions, _ = demonstrations(builder, rng, 40)
    config = PolicyConfig(members=2, components=4, hidden_width=8, epochs=1)
    with pytest.raises(ValueError, match='at least 2 episodes'):
        train_policy(maps, distances, actions, husky, config, np.zeros(40))
    with pytest.raises(ValueError, match="'fly'"):
        train_policy(maps, distances, np.array(['fly'] * 40), husky, config)
    with pytest.raises(ValueError, match=r'\[0, 6\]'):
        train_policy(maps, distances, np.full(40, 7), husky, config)
    with pytest.raises(ValueError, match='same length'):
        train_policy(maps, distances[:10], actions, husky, config)
    with pytest.raises(ValueError, match='filled in by training'):
        train_policy(maps, distances, actions, husky, config, manifest={'seeds': [1]})


def test_config_is_validated():
    with pytest.raises(ConfigError, match='PolicyConfig.members must be in'):
        PolicyConfig(members=0)
    assert PolicyConfig().hidden == (64, 64)


def test_an_untrained_policy_acts(builder, husky):
    rng = np.random.default_rng(7)
    maps, distances, _, _ = demonstrations(builder, rng, 30)
    featurizer = PCAFeaturizer(k=16).fit(maps, distances)
    policy = EnsemblePolicy(featurizer, husky)
    out = policy.act(policy.featurize(maps[0], distances[0]))
    assert out.probs.shape == (5, 7)
    with pytest.raises(ValueError, match='components'):
        EnsemblePolicy(featurizer, husky, PolicyConfig(components=8))


def test_bench_policy_reports_the_step_cost(tmp_path, trained, capsys):
    from remove_nav.benchmarks import policy as bench
    model = trained[0].save(tmp_path / 'policy.pt')
    out = tmp_path / 'bench.json'
    result = bench.run(['--model', str(model), '--steps', '50', '--warmup', '5',
                        '--json', str(out)])
    assert json.loads(out.read_text()) == result
    assert result['members'] == TOY.members and result['map_shape'] == [21, 21]
    assert result['step_fraction_median'] == pytest.approx(result['step_ms_median'] / 50.0)
    assert result['step_ms_median'] > 0 and isinstance(result['target_met'], bool)
    printed = capsys.readouterr().out
    assert 'of a 50 ms control period' in printed and str(model) in printed
