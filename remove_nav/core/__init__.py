"""
Pure cores of remove_nav: numpy, torch and llama_cpp only.

Nothing under this package imports rclpy or any ``*_msgs`` package, sleeps, spins, prints or
reads the clock; time comes in as an argument. A test enforces the import rule.
"""

__version__ = '0.1.0'
