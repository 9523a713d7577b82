"""
Test-session set-up: an isolated ROS graph for every test process.

Each pytest process (each pytest-xdist worker, too) gets its own ROS_DOMAIN_ID and localhost-only
discovery before anything imports rclpy, so the workers of one run, parallel runs and a
developer's live robot never hear each other.
"""

import os
import pathlib

# Two cores shared by everything: BLAS thread pools only add contention here.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')


def _domain_id() -> int:
    """Pick a domain no other worker of this run uses, and likely none of another run."""
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
    run = os.environ.get('PYTEST_XDIST_TESTRUNUID')
    run = int(run, 16) if run else os.getpid()
    # Fast DDS's port formula leaves domains 0-101 usable; 0-9 stay free for people's robots.
    slots = 92 // workers
    return 10 + (run % slots) * workers + worker


os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')

REPO = pathlib.Path(__file__).resolve().parents[1]
