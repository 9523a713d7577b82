"""
Moving on past what the person helped with, and moving on by itself when nobody answers.

Moving on with the obstacle still in view: what the person helped with is left out of the
policy's input, kept for the emergency stop unless the robot was driven through it, and a new
obstacle is still seen; and the loop moves on by itself when nobody answers, if told to.
"""

import math

import numpy as np
import pytest

from remove_nav.core.costmap import CostmapConfig
from remove_nav.core.helped import HelpedObstacles
from remove_nav.core.loop import HuskyEmbodiment, LoopConfig, RemoveLoop
from remove_nav.core.policy import EnsemblePolicy
from remove_nav.core.protocol import Mode

CFG = CostmapConfig()
GOAL = (10.0, 0.0)


def layer_with(*boxes, pose=(0.0, 0.0, 0.0)):
    """Build an obstacle layer seen from ``pose`` with odom-frame boxes ``(x0, x1, y0, y1)``."""
    centres = (np.arange(CFG.size_cells) + 0.5 - 0.5 * CFG.size_cells) * CFG.resolution
    x, y = np.meshgrid(centres, centres)          # [row, col] = [+y, +x]
    px, py, yaw = pose
    ox = px + math.cos(yaw) * x - math.sin(yaw) * y
    oy = py + math.sin(yaw) * x + math.cos(yaw) * y
    layer = np.zeros_like(x, dtype=np.float32)
    for x0, x1, y0, y1 in boxes:
        layer[(ox >= x0) & (ox <= x1) & (oy >= y0) & (oy <= y1)] = 1.0
    return layer


CRATE = (1.2, 1.6, -0.4, 0.4)          # ahead, in the way
SHELF = (-1.0, 1.0, 1.6, 1.9)          # beside, out of the way to the goal


def test_out_of_the_way_obstacles_are_not_the_policy_s_to_see_but_the_stop_s():
    memory = HelpedObstacles(CFG)
    seen = layer_with(CRATE, SHELF)
    for_policy, for_stop = memory.views((0.0, 0.0, 0.0), seen, GOAL)
    assert for_stop is seen
    assert for_policy.sum() == layer_with(CRATE).sum() > 0


def test_a_helped_obstacle_is_left_out_of_the_policy_s_view_but_not_the_stop_s():
    memory = HelpedObstacles(CFG)
    pose = (0.0, 0.0, 0.0)
    memory.waiting(pose, layer_with(CRATE))
    assert memory.empty, 'nothing is known until help comes'
    memory.helped()
    # Later, from another pose, the same crate (and a new one) in view.
    later = (0.6, 0.3, 0.2)
    new = (2.4, 2.8, 0.2, 0.8)
    seen = layer_with(CRATE, new, pose=later)
    for_policy, for_stop = memory.views(later, seen, GOAL)
    assert np.array_equal(for_stop, seen), 'the stop still sees the crate'
    assert for_policy.sum() == layer_with(new, pose=later).sum() > 0, \
        'the policy sees only the new obstacle'


def test_what_the_person_had_the_robot_drive_through_no_longer_stops_it():
    memory = HelpedObstacles(CFG)
    cloth = (1.0, 1.6, -2.0, 2.0)
    memory.waiting((0.0, 0.0, 0.0), layer_with(cloth))
    memory.helped()
    for x in np.arange(0.0, 2.01, 0.05):      # "drive through the cloth, 2 m"
        memory.executing((x, 0.0, 0.0), layer_with(cloth, pose=(x, 0.0, 0.0)))
    crate = (3.2, 3.6, -0.3, 0.3)
    seen = layer_with(cloth, crate, pose=(2.0, 0.0, 0.0))
    for_policy, for_stop = memory.views((2.0, 0.0, 0.0), seen, GOAL)
    assert for_stop.sum() == layer_with(crate, pose=(2.0, 0.0, 0.0)).sum() > 0
    assert for_policy.sum() == for_stop.sum()


def test_passing_beside_an_obstacle_is_not_driving_through_it():
    memory = HelpedObstacles(CFG)
    memory.waiting((0.0, 0.0, 0.0), layer_with(CRATE))
    memory.helped()
    for x in np.arange(0.0, 2.01, 0.05):      # 0.75 m beside the crate's edge
        memory.executing((x, -1.15, 0.0), layer_with(CRATE, pose=(x, -1.15, 0.0)))
    seen = layer_with(CRATE, pose=(0.5, -1.15, 0.0))
    _, for_stop = memory.views((0.5, -1.15, 0.0), seen, GOAL)
    assert np.array_equal(for_stop, seen)


def test_unanswered_requests_teach_nothing_and_a_new_goal_forgets():
    memory = HelpedObstacles(CFG)
    memory.waiting((0.0, 0.0, 0.0), layer_with(CRATE))
    memory.unanswered()
    assert memory.empty
    memory.waiting((0.0, 0.0, 0.0), layer_with(CRATE))
    memory.helped()
    assert not memory.empty
    memory.forget()
    assert memory.empty


@pytest.fixture(scope='module')
def policy():
    return EnsemblePolicy.load_default()


def test_the_loop_moves_on_by_itself_only_when_told_to(policy):
    for timeout, moved in ((0.0, False), (5.0, True)):
        config = LoopConfig(help_timeout_s=timeout)
        loop = RemoveLoop(HuskyEmbodiment(policy, config), config)
        loop.set_goal(GOAL, 0.0)
        loop.on_help_request({'reason': 'uncertainty rose', 'origin': 'monitor'}, 1.0)
        layer = np.zeros((CFG.size_cells, CFG.size_cells), np.float32)
        reasons = []
        for k in range(1, 200):                # 10 s of nobody answering
            t = 1.0 + 0.05 * k
            reasons += [tr.reason for tr in loop.step(t, (0.0, 0.0, 0.0), t, layer,
                                                      t).transitions]
        assert (loop.mode == Mode.NAVIGATING) == moved
        assert reasons == (['nobody answered in 5 s: moving on'] if moved else [])
        assert loop.body.memory.empty, 'nobody helped, so nothing was learnt'
