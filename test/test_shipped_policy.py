"""The shipped default policy, measured in the simulator (issue 4's acceptance numbers)."""

import numpy as np
import pytest

from remove_nav.commands.train import calibrate
from remove_nav.core.costmap import CostmapConfig
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.runners.episode import free_driving_success

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def policy():
    return EnsemblePolicy.load_default()


def test_the_shipped_policy_says_how_it_was_made(policy):
    m = policy.manifest
    assert m['dataset']['episodes'] == 120 and m['dataset']['seed'] == 0
    assert m['costmap'] == CostmapConfig().to_mapping()
    assert min(m['training']['member_val_accuracy']) > 0.85
    assert m['command'].startswith('remove-nav train')


def test_it_reaches_random_goals_in_obstacle_free_worlds(policy):
    episodes = free_driving_success(policy, episodes=20, seed=2000)
    reached = sum(e.reached for e in episodes)
    assert reached >= 19, f'{reached}/20 reached the goal'
    assert max(e.straight_line for e in episodes) > 15.0      # goals up to 20 m away


def test_epistemic_uncertainty_rises_near_novel_solid_obstacles(policy):
    summary = calibrate(policy, CostmapConfig(), seeds=(3,), free_episodes=6)
    assert summary['ratio_of_medians'] >= 10.0, summary
    assert summary['auroc'] >= 0.98, summary
    assert summary['n_novel'] > 50 and np.isfinite(summary['free_median_epistemic'])
