"""Expert demonstrations from the simulator and from real rosbag2 files."""

from bagutil import write_drive_bag
import numpy as np
import pytest
from remove_nav.bags.reading import BagError, demonstrations_from_bag
from remove_nav.core.actions import load_action_set
from remove_nav.core.costmap import CostmapConfig
from remove_nav.core.demonstrations import (concatenate, DemonstrationError, Demonstrations,
                                            DRIVING_ACTIONS, snap_to_action)
from remove_nav.core.policy import EnsemblePolicy
from remove_sim import load_scenario
from remove_sim.demonstrations import collect, Pushes

HUSKY = load_action_set('husky')


def test_snapping_picks_the_nearest_primitive():
    assert HUSKY.names[snap_to_action(0.8, 0.0, HUSKY)] == 'forward'
    assert HUSKY.names[snap_to_action(0.5, 0.45, HUSKY)] == 'forward_left'
    assert HUSKY.names[snap_to_action(0.55, -0.6, HUSKY)] == 'forward_right'
    assert HUSKY.names[snap_to_action(0.0, 1.0, HUSKY)] == 'turn_left'
    assert HUSKY.names[snap_to_action(0.0, -0.7, HUSKY)] == 'turn_right'
    assert HUSKY.names[snap_to_action(-0.5, 0.0, HUSKY)] == 'backward'
    assert HUSKY.names[snap_to_action(0.0, 0.0, HUSKY)] == 'stop'
    assert HUSKY.names[snap_to_action(0.0, 0.0, HUSKY, ('forward', 'turn_left'))] in \
        ('forward', 'turn_left')


@pytest.fixture(scope='module')
def sim_demos():
    return collect(load_scenario('train'), HUSKY, episodes=3, seed=11)


def test_collect_drives_training_worlds_to_their_goals(sim_demos):
    demos = sim_demos
    assert demos.episodes == 3 and demos.episodes_succeeded == 3
    L = CostmapConfig().size_cells
    assert demos.costmaps.shape == (len(demos), L, L)
    names = [demos.action_names[a] for a in demos.actions]
    # It turns both ways and mostly drives forward; it never stops or reverses on the way.
    assert {'turn_left', 'turn_right'} & set(names) and names.count('forward') > len(names) / 3
    assert 'stop' not in names and 'backward' not in names
    # Goal distance shrinks over each episode; the last record is near the goal.
    for e in range(3):
        d = demos.goal_distances[demos.episode_ids == e]
        assert d[0] > d[-1] and d[-1] < 1.0
    # Obstacle-free worlds: the obstacle layer is empty, so maps are the distance layer only.
    assert float(demos.costmaps.max()) < CostmapConfig().obstacle_weight


def test_collect_is_seeded():
    a = collect(load_scenario('train'), HUSKY, episodes=1, seed=5)
    b = collect(load_scenario('train'), HUSKY, episodes=1, seed=5)
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.costmaps, b.costmaps)


def test_save_load_round_trip(sim_demos, tmp_path):
    path = tmp_path / 'demos.npz'
    sim_demos.save(path)
    back = Demonstrations.load(path)
    assert np.array_equal(back.actions, sim_demos.actions)
    assert np.array_equal(back.costmaps, sim_demos.costmaps)
    assert back.action_names == HUSKY.names
    assert back.config['costmap'] == CostmapConfig().to_mapping()
    assert back.episodes_succeeded == 3


def test_bad_demonstration_files_are_named(tmp_path):
    junk = tmp_path / 'junk.npz'
    junk.write_bytes(b'not a zip file')
    with pytest.raises(DemonstrationError, match='junk.npz: cannot read'):
        Demonstrations.load(junk)
    good = tmp_path / 'good.npz'
    np.savez_compressed(good, actions=np.zeros(1000))
    cut = tmp_path / 'cut.npz'
    cut.write_bytes(good.read_bytes()[:200])
    with pytest.raises(DemonstrationError, match='cut.npz: cannot read'):
        Demonstrations.load(cut)
    partial = tmp_path / 'partial.npz'
    np.savez(partial, actions=np.zeros(3))
    with pytest.raises(DemonstrationError, match=r"missing \['costmaps'"):
        Demonstrations.load(partial)


def test_the_expert_drives_indoor_sites_without_touching_them():
    # Indoor layouts: walls and furniture are in the cost maps, and the expert, not pushed,
    # reaches every goal without a collision (the straight way is clear by construction).
    demos = collect(load_scenario('office'), HUSKY, episodes=3, seed=20000,
                    pushes=Pushes(chance=0.0))
    assert demos.episodes_succeeded == 3
    assert float(demos.costmaps.max()) >= CostmapConfig().obstacle_weight


def test_pushes_and_a_learner_change_what_is_driven_not_who_labels_it():
    # Pushed, the robot visits states off the straight way; with a learner driving (DAgger),
    # the states are the policy's own. The labels stay the expert's driving actions.
    office = load_scenario('office')
    plain = collect(office, HUSKY, episodes=1, seed=20001, pushes=Pushes(chance=0.0))
    pushed = collect(office, HUSKY, episodes=1, seed=20001)
    learner = EnsemblePolicy.load_default()
    led = collect(office, HUSKY, episodes=1, seed=20001, learner=learner)
    for demos in (pushed, led):
        n = min(len(plain), len(demos))
        assert not np.allclose(plain.poses[:n], demos.poses[:n], atol=0.05)
        assert set(np.array(HUSKY.names)[demos.actions]) <= set(DRIVING_ACTIONS)
    assert pushed.config['pushes']['chance'] > 0 and led.config['learner']
    assert plain.config['learner'] is None


def test_demonstrations_of_open_ground_and_sites_train_together(sim_demos, tmp_path):
    office = collect(load_scenario('office'), HUSKY, episodes=2, seed=20000)
    both = concatenate([sim_demos, office], ['open.npz', 'office.npz'])
    assert len(both) == len(sim_demos) + len(office) and both.episodes == 5
    assert np.array_equal(both.actions[len(sim_demos):], office.actions)
    sources = [p['source'] for p in both.config['sources']]
    assert sources == ['simulation:train', 'simulation:office']
    both.save(tmp_path / 'both.npz')
    assert Demonstrations.load(tmp_path / 'both.npz').episodes == 5
    other = dict(office.config, costmap=dict(office.config['costmap'], resolution=0.1))
    with pytest.raises(DemonstrationError, match='office.npz: its costmap differs'):
        concatenate([sim_demos, Demonstrations(**{**office.__dict__, 'config': other})],
                    ['open.npz', 'office.npz'])


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_demonstrations_from_a_real_bag(tmp_path, storage):
    bag = tmp_path / f'drive_{storage}'
    write_drive_bag(bag, seconds=7.0, storage=storage, topics={'scan': '/front/scan'})
    demos = demonstrations_from_bag(bag, HUSKY, CostmapConfig(), scan_topic='/front/scan',
                                    goal=(14.0, 0.0))
    assert 65 <= len(demos) <= 71                       # 10 Hz scans over 7 s
    names = [demos.action_names[a] for a in demos.actions]
    assert names.count('forward') > len(names) / 2
    assert demos.goal_distances[0] > demos.goal_distances[-1]
    # The tree 7 m ahead is within the 4 m map by the end: obstacles show in the maps.
    assert demos.costmaps[-1].max() >= CostmapConfig().obstacle_weight


def test_bag_problems_are_named(tmp_path):
    bag = tmp_path / 'drive'
    write_drive_bag(bag, seconds=1.0)
    with pytest.raises(BagError, match=r"no messages on 'lidar'.*topics in the bag: "
                                       r"\['cmd_vel', 'odom', 'scan'\]"):
        demonstrations_from_bag(bag, HUSKY, CostmapConfig(), scan_topic='lidar')
    with pytest.raises(BagError, match='no bag at'):
        demonstrations_from_bag(tmp_path / 'nowhere', HUSKY, CostmapConfig())
    db3 = next(bag.glob('*.db3'))
    db3.write_bytes(db3.read_bytes()[:2000])
    with pytest.raises(BagError, match='truncated or'):
        demonstrations_from_bag(bag, HUSKY, CostmapConfig())
