"""RE-MOVE for ROS 2 Jazzy: a learned navigation policy that asks for help and moves on."""

from remove_nav.core import __version__

__all__ = ['__version__']
