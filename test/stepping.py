"""The in-process sensing of tests that step the RE-MOVE loop in the PyBullet world."""

from remove_nav.core.transport import obstacle_layer_as_sent, scan_as_sent


def sensed_layer(world, builder):
    """One scan of ``world`` into ``builder``, as the nodes get it: the obstacle layer sent."""
    scan = world.scan()
    grid = builder.update(**scan_as_sent(scan.ranges, scan.angle_min, scan.angle_increment,
                                         scan.range_min, scan.range_max),
                          robot_pose=world.pose(), goal=world.goal)
    return obstacle_layer_as_sent(grid, builder.config)
