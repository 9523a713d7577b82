"""
What drives the core loop: bringup and lockstep, episodes, the grid-world study, the replay.

Every node in one process and the lockstep driver (``bringup``), the in-process episode, the
grid-world episode and study, the offline replay of a bag. Each runner steps the same
:class:`~remove_nav.core.loop.RemoveLoop` and :class:`~remove_nav.core.monitor.HelpMonitor`;
runners import the core, the nodes and the bags, never a command.
"""
