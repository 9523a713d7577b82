"""
A scenario's scene as the robot senses it from a pose: ``remove-nav translate --scene``.

The grounding benchmark and tests place the robot the same way.
"""

import dataclasses


def view_at(scene: str, seed: int, pose):
    """
    Return the robot's view at ``pose`` = ``(x [m], y [m], yaw [rad])`` in a scenario world.

    One simulated LiDAR scan there, through the cost map builder and the published map's
    0..100 scaling, as the language node receives it.

    :raises ConfigError: for an unknown scenario or a bad file.
    """
    from remove_nav.core.costmap import CostmapBuilder
    from remove_nav.core.language.grounding import View
    from remove_nav.core.transport import obstacle_layer_as_sent, scan_as_sent
    from remove_sim.scenario import load_scenario, Pose2D
    from remove_sim.world import HuskyWorld

    scenario = load_scenario(scene).sample(seed)
    scenario = dataclasses.replace(scenario, start=Pose2D(*(float(v) for v in pose)))
    with HuskyWorld(scenario, seed=seed) as world:
        scan = world.scan()
        builder = CostmapBuilder()
        grid = builder.update(**scan_as_sent(scan.ranges, scan.angle_min, scan.angle_increment,
                                             scan.range_min, scan.range_max),
                              robot_pose=world.pose(), goal=world.goal)
    return View(obstacle_layer_as_sent(grid, builder.config), builder.config)
