"""Thin rclpy nodes: message -> conversions -> core -> conversions -> publish."""

import signal

from remove_nav.core.settings import ConfigError


class Reasons:
    """Log each distinct problem once, and again only after it went away and came back."""

    def __init__(self, logger):
        self._logger = logger
        self._active = set()

    def warn(self, key, text):
        if key not in self._active:
            self._active.add(key)
            self._logger.warn(text)

    def clear(self, *keys):
        self._active.difference_update(keys or set(self._active))

    def accept(self, key, what, parse, *args):
        """``parse(*args)``, or None after warning (once) that ``what`` was ignored, and why."""
        try:
            value = parse(*args)
        except ValueError as exc:
            self.warn(key, f'{what} ignored: {exc}')
            return None
        self.clear(key)
        return value


def run_node(factory, name, args=None, startup_errors=()):
    """
    The Jazzy ``main`` of one node: init, build, spin until Ctrl-C or shutdown, clean up.

    A node that cannot start because of its configuration (a bad parameter, a missing model)
    logs why and exits with status 2, instead of a traceback.

    :param factory: builds the node (called after ``rclpy.init``).
    :param name: the node's name, for the start-up error.
    :param startup_errors: exception types, besides ``ConfigError``, that mean "cannot start".
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    try:
        node = factory()
    except (ConfigError,) + tuple(startup_errors) as exc:
        rclpy.logging.get_logger(name).error(str(exc))
        rclpy.try_shutdown()
        raise SystemExit(2)
    try:
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        _ignore_interrupts()
    except KeyboardInterrupt:
        # rclpy's handler shuts the context down and passes Ctrl-C on to Python's: spin can
        # end on the first and the KeyboardInterrupt land a moment later, here.
        _ignore_interrupts()
    finally:
        # Cleanup (zero velocity, closing the simulator) must not be cut short.
        node.destroy_node()
        rclpy.try_shutdown()


def _ignore_interrupts():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
