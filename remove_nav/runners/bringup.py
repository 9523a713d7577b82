"""
Every node in one process, and the lockstep driver.

``remove-nav up``, the demo and the lockstep benchmarks build the graph here. One executor
spins the nodes, as ``examples_rclpy_executors/composed.py`` does (the
SingleThreadedExecutor; ``--threads N`` for a MultiThreadedExecutor); the parameters come from
``config/remove_nav.yaml`` (or ``--params-file``), applied to each node by name, with
``use_sim_time`` set on every node but the simulator when it runs.
"""

import contextlib
import time
from typing import List, Optional

from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor, TimeoutException
from rclpy.parameter import Parameter

from remove_nav.core.loop import CONTROL_HZ
from remove_nav.core.paths import config_dir

DEFAULT_PARAMS = config_dir() / 'remove_nav.yaml'


def build_nodes(context=None, use_sim: bool = True, scenario: Optional[str] = None,
                seed: Optional[int] = None, operator: str = 'scripted', lockstep: bool = False,
                real_time_factor: Optional[float] = None, gui: bool = False,
                llm: bool = True, planner: str = 'remove', driven: bool = False,
                namespace: Optional[str] = None) -> List:
    """
    Create the graph's nodes (the caller adds them to an executor and destroys them).

    :param use_sim: also run ``husky_sim``; every other node then uses sim time.
    :param operator: ``scripted`` (the simulated person who sees the world, only with the
        simulator), ``described`` (the simulated person who knows only what the requests say),
        ``none`` (nobody answers; a console or a real person may, on remove/instruction).
    :param lockstep: the simulator waits for each control period's cmd_vel.
    :param driven: the simulator has no loop of its own: :class:`Lockstep` drives it.
    :param planner: ``remove`` (cost map, policy, monitor, language) or ``dwa`` (the
        ``dwa_baseline`` node in their place; nobody is asked anything).
    :param namespace: every node (and so every relative topic) under it, as a robot of a
        fleet (``robot1``); ``/clock`` stays global.
    """
    if planner not in ('remove', 'dwa'):
        raise ValueError(f"planner must be 'remove' or 'dwa', got {planner!r}")
    from remove_nav.nodes.costmap_builder import CostmapBuilderNode
    from remove_nav.nodes.language_feedback import LanguageFeedbackNode
    from remove_nav.nodes.policy import PolicyNode
    from remove_nav.nodes.uncertainty_monitor import UncertaintyMonitorNode
    sim_time = [Parameter('use_sim_time', value=True)] if use_sim else []
    common = {'context': context} if context is not None else {}
    if namespace:
        common['namespace'] = namespace
    nodes = []
    if use_sim:
        from remove_sim.sim_node import HuskySimNode, ScriptedOperatorNode
        overrides = [Parameter('gui', value=gui)]
        if scenario is not None:
            overrides.append(Parameter('scenario', value=scenario))
        if seed is not None:
            overrides.append(Parameter('seed', value=seed))
        if real_time_factor is not None:
            overrides.append(Parameter('real_time_factor', value=float(real_time_factor)))
        if lockstep:
            overrides.append(Parameter('lockstep_hz', value=CONTROL_HZ))
        nodes.append(HuskySimNode(driven=driven, parameter_overrides=overrides, **common))
        if operator in ('scripted', 'described'):
            op = [p for p in overrides if p.name in ('scenario', 'seed')]
            op.append(Parameter('knows', value=operator))
            if driven:        # the lockstep's own graph: no robot to watch for
                op.append(Parameter('platform_wait_s', value=0.0))
            nodes.append(ScriptedOperatorNode(parameter_overrides=sim_time + op, **common))
    if planner == 'dwa':
        from remove_nav.nodes.dwa_baseline import DWABaselineNode
        return nodes + [DWABaselineNode(parameter_overrides=sim_time, **common)]
    language = sim_time + ([] if llm else [Parameter('translator.llm.enabled', value=False)])
    nodes += [CostmapBuilderNode(parameter_overrides=sim_time, **common),
              PolicyNode(parameter_overrides=sim_time, **common),
              UncertaintyMonitorNode(parameter_overrides=sim_time, **common),
              LanguageFeedbackNode(parameter_overrides=language, **common)]
    return nodes


def ros_args(params_file) -> List[str]:
    return ['--ros-args', '--params-file', str(params_file)]


@contextlib.contextmanager
def running(nodes, context=None, threads: int = 1):
    """
    Yield an executor with ``nodes``; destroy them afterwards.

    :param threads: 1: rclpy's SingleThreadedExecutor, every callback in turn; more: a
        MultiThreadedExecutor of that many threads. ``remove-nav bench graph`` measured the
        whole graph on 2 cores: one thread keeps real time at 0.22 to 0.34 of a core; 4 threads
        took a whole core and fell to 0.22-0.39x real time, the threads taking the
        interpreter from each other (README).
    """
    if threads == 1:
        executor = SingleThreadedExecutor(context=context)
    else:
        executor = MultiThreadedExecutor(num_threads=threads, context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        yield executor
    finally:
        # Stop spinning first: a node destroyed under a running timer (the simulator's
        # physics client) raises in the executor's threads.
        executor.shutdown(timeout_sec=5.0)
        for node in reversed(nodes):
            node.destroy_node()


class Lockstep:
    """
    The graph of one process in deterministic lockstep with the simulator.

    One thread runs every callback, in cycles of one control period. At each control instant
    ``t_k`` the simulator publishes odometry, then (when one is due) a scan, then the clock,
    and after each the graph is run until nothing is left to do: the cost map of the scan at
    ``t_k`` is in the policy's hands before its tick at ``t_k``, and what the tick sets off
    (the monitor's request, the operator's words, the steps) is handled before the world
    moves on. The same inputs give the same ticks, run after run; the in-process runner
    (:mod:`remove_nav.runners.episode`) follows the same cycle.

    :param nodes: every node of the graph, the driven ``husky_sim`` among them.
    :param control_hz: the policy's control rate [Hz].
    """

    def __init__(self, nodes, context=None, control_hz: float = CONTROL_HZ):
        from remove_sim.sim_node import HuskySimNode
        # Several simulators (a fleet, one world per robot) step together; the first one's
        # clock is the graph's /clock.
        self.sims = [n for n in nodes if isinstance(n, HuskySimNode)]
        self.sim = self.sims[0]
        self.period = 1.0 / control_hz
        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)

    def warm_up(self, quiet_s: float = 0.2, limit_s: float = 5.0):
        """Let discovery match every publisher with its subscribers before the first cycle."""
        started = last_change = time.monotonic()
        matched = -1
        while time.monotonic() - started < limit_s:
            self.settle()
            now_matched = sum(pub.get_subscription_count() for node in self.executor.get_nodes()
                              for pub in node.publishers)
            if now_matched != matched:
                matched, last_change = now_matched, time.monotonic()
            elif time.monotonic() - last_change >= quiet_s:
                return
            time.sleep(0.01)

    def settle(self, limit: int = 100_000):
        """
        Run callbacks until a wait finds none ready.

        In-process delivery makes a message ready as it is published.
        """
        handled = 0
        for _ in range(limit):
            try:
                handler, _, _ = self.executor.wait_for_ready_callbacks(timeout_sec=0.0)
            except TimeoutException:
                # With a zero timeout rclpy raises at the end of every pass, also one that
                # yielded work: only a pass that found nothing means the graph is quiet.
                if not handled:
                    return
                handled = 0
                continue
            handler()
            handled += 1
            if handler.exception() is not None:
                raise handler.exception()
        raise RuntimeError(f'lockstep: the graph did not settle within {limit} callbacks')

    def cycle(self):
        """One control period: sense, tick, react, move."""
        for sim in self.sims:
            sim.publish_odometry()
        self.settle()
        due = [sim for sim in self.sims if sim.scan_due]
        for sim in due:
            sim.publish_scan()
        if due:
            self.settle()
        self.sim.publish_clock()
        self.settle()
        for sim in self.sims:
            sim.advance(self.period)

    def shutdown(self):
        self.executor.shutdown(timeout_sec=1.0)


@contextlib.contextmanager
def in_lockstep(nodes, context=None, control_hz: float = CONTROL_HZ):
    """Yield a warmed-up :class:`Lockstep` of ``nodes`` for the block; destroy the nodes after."""
    step = Lockstep(nodes, context=context, control_hz=control_hz)
    try:
        step.warm_up()
        yield step
    finally:
        step.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
