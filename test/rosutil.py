"""Helpers for in-process ROS tests: a private context and bounded spinning."""

import contextlib
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor


@contextlib.contextmanager
def ros_context():
    """Yield a private rclpy context (its own DDS participant set), shut down afterwards."""
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@contextlib.contextmanager
def executor_with(context, *nodes):
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        yield executor
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def spin_until(executor, condition, timeout_s=10.0, every=None):
    """
    Spin in a bounded loop until ``condition()`` holds; True if it did before the deadline.

    :param every: called once per iteration (e.g. to keep publishing a command).
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if every is not None:
            every()
        executor.spin_once(timeout_sec=0.01)
        if condition():
            return True
    return condition()
