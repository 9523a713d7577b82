"""
The Clearpath Husky A200 as this package models it.

Its chassis and footprint from ``base_link``, and the limits and wheels of its ROS 2 Jazzy
controller.

Every component that needs the robot's size (the loop's emergency stop, the DWA footprint,
the report's maps, the benchmark's bumper distance) or its limits (the loop's clamp, the step
executor's braking, the DWA window, the simulated base) reads it here. The limits and wheels
are Clearpath's ``clearpath_control/config/a200/control/diff_4wd.yaml`` (Jazzy).
"""

LENGTH = 0.99
"""Chassis length [m] (Clearpath A200 user manual: 990 mm)."""

WIDTH = 0.67
"""Chassis width [m] (670 mm)."""

HALF_LENGTH = 0.5
"""``base_link`` to the front (and back) bumper [m]: half the length, rounded up."""

HALF_WIDTH = 0.34
"""``base_link`` to either side [m]: half the width, rounded up."""

MAX_LINEAR_SPEED = 1.0
"""Largest |v| of the base [m/s] (``linear.x.max_velocity``)."""

MAX_ANGULAR_SPEED = 1.0
"""Largest |omega| of the base [rad/s] (``angular.z.max_velocity``)."""

MAX_LINEAR_ACCEL = 1.0
"""Linear acceleration limit [m/s^2] (``linear.x.max_acceleration``)."""

MAX_ANGULAR_ACCEL = 1.0
"""Angular acceleration limit [rad/s^2] (``angular.z.max_acceleration``)."""

WHEEL_RADIUS = 0.1651
"""[m] (``wheel_radius``)."""

WHEEL_SEPARATION = 0.555
"""[m] (``wheel_separation``)."""

WHEEL_SEPARATION_MULTIPLIER = 1.875
"""Skid-steer slip (``wheel_separation_multiplier``): wheel speeds use 0.555 x 1.875 m."""


def footprint_halves(length=None, width=None):
    """
    Return ``(half_length, half_width)`` [m] of a robot ``length`` x ``width`` [m].

    None keeps that dimension the A200's: a bag of another robot is read with its own size.

    :raises ValueError: for a size that is not 0.05 to 10 m.
    """
    halves = []
    for what, value, default in (('length', length, HALF_LENGTH), ('width', width, HALF_WIDTH)):
        if value is None:
            halves.append(default)
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not 0.05 <= value <= 10.0:
            raise ValueError(f"the robot's {what} must be 0.05 to 10 m, got {value!r}")
        halves.append(value / 2.0)
    return tuple(halves)
