"""
The Clearpath Husky A200 as this package models it: chassis and footprint from ``base_link``.

Every component that needs the robot's size (the loop's emergency stop, the DWA footprint,
the report's maps, the benchmark's bumper distance) reads it here.
"""

LENGTH = 0.99
"""Chassis length [m] (Clearpath A200 user manual: 990 mm)."""

WIDTH = 0.67
"""Chassis width [m] (670 mm)."""

HALF_LENGTH = 0.5
"""``base_link`` to the front (and back) bumper [m]: half the length, rounded up."""

HALF_WIDTH = 0.34
"""``base_link`` to either side [m]: half the width, rounded up."""
