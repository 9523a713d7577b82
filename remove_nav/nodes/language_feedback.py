"""
``language_feedback``: the operator's words -> a validated action sequence for the policy.

Subscribes ``remove/instruction`` (``std_msgs/String``, free text), ``remove/help_request``
and ``remove/costmap`` (the robot's view: "drive through it", "go around the tree on the left"
are grounded in the latest map, no older than ``view_max_age_s``; the steps worked out are
said back in the feedback and carried out without a "yes"); publishes
``remove/action_sequence`` (JSON, schema ``remove/action_sequence/v1``) and
``remove/feedback`` (JSON, schema ``remove/feedback/v1``: accepted with the steps and their
source, awaiting confirmation, or rejected with the reason).

The deterministic parser answers at once, in the subscription callback; only text it cannot
account for goes to the local LLM, on a worker thread, so a slow or hung model never blocks
the node. "stop" and "cancel" are always handled at once, also while the model is thinking or
the robot is carrying out steps. An LLM plan is only executed after the operator confirms it
("yes"). The model loads in the background; until it is ready, or if it fails, the parser
alone serves and the feedback says so once.
"""

import dataclasses
import queue
import threading

from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from remove_nav import conversions
from remove_nav.core import protocol
from remove_nav.core.actions import load_action_set
from remove_nav.core.language import Translator, TranslatorSettings
from remove_nav.core.language.lexicon import NO_REPLY, RESUME_REPLY, YES_REPLY
from remove_nav.core.protocol import Topic
from remove_nav.core.settings import setting, Settings
from remove_nav.nodes import (Diagnostics, diagnostics_setting, OK, Readers, Reasons, run_node,
                              WARN)
from remove_nav.params import declare_settings
from std_msgs.msg import String


@dataclasses.dataclass(frozen=True)
class LanguageNodeConfig(Settings):
    """Parameters of the ``language_feedback`` node."""

    action_set: str = setting('husky', 'Action set name (config/actions) or YAML path.',
                              read_only=True)
    queue_size: int = setting(8, 'Instructions waiting for the language model at most; more '
                              'are refused with a reason.', low=1, high=1000, read_only=True)
    confirm_timeout_s: float = setting(120.0, 'A plan awaiting "yes" expires after this [s].',
                                       low=1.0, high=3600.0)
    view_max_age_s: float = setting(
        2.0, 'References said without an amount ("through it") are grounded in the latest '
             'remove/costmap no older than this [s]; older or none: the answer asks how far.',
        low=0.1, high=60.0)
    translator: TranslatorSettings = setting(TranslatorSettings(), 'How text becomes steps.')
    diagnostics_topic: str = diagnostics_setting()


class LanguageFeedbackNode(Node):
    """Operator text in, action sequences and feedback out."""

    def __init__(self, **kwargs):
        super().__init__('language_feedback', **kwargs)
        self.config = declare_settings(self, LanguageNodeConfig)
        cfg = self.config
        self.action_set = load_action_set(cfg.action_set)
        self.parser_only = Translator(self.action_set, settings=cfg.translator)
        self.translator = Translator.with_llm(self.action_set, cfg.translator)
        self.sequences_sent = 0
        self._pending = None            # (translation, text, stamp) awaiting "yes"
        self._help = None
        self._previous = None
        self._said_llm_state = None
        self._lock = threading.Lock()
        self._queue = queue.Queue(maxsize=cfg.queue_size)
        self.sequence_pub = self.create_publisher(String, Topic.ACTION_SEQUENCE, 10)
        self.feedback_pub = self.create_publisher(String, Topic.FEEDBACK, 10)
        self.reasons = Reasons(self.get_logger())
        self.create_subscription(String, Topic.INSTRUCTION, self.reasons.guard(
            'instruction-failed', 'instruction', self._on_instruction), 100)
        self.create_subscription(String, Topic.HELP_REQUEST, self.reasons.guard(
            'help-failed', 'help request', self._on_help), 10)
        # The robot's view, decoded only when an instruction needs it.
        self.readers = Readers(self)
        self._costmap = self.readers.latest(OccupancyGrid, Topic.COSTMAP, 1)
        self._worker = threading.Thread(target=self._work, name='language-llm', daemon=True)
        self._worker.start()
        self.create_timer(1.0, self._report_llm_state)
        self.diagnostics = Diagnostics(self, self._diagnose, topic=cfg.diagnostics_topic)
        self.get_logger().info(f'translating instructions into the {self.action_set.name} '
                               f'action set {list(self.action_set.names)}')

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- outputs -------------------------------------------------------------------------
    def _feedback(self, status, text, message, **extra):
        self.feedback_pub.publish(conversions.json_msg(
            protocol.feedback(self.now(), status, text, message, **extra)))
        # rclpy wants one severity per call site.
        if status == 'rejected':
            self.get_logger().warn(f'rejected: {text[:80]!r}: {message}')
        else:
            self.get_logger().info(f'{status}: {text[:80]!r}: {message}')

    def _send(self, command, text, steps=(), source='parser', through=()):
        self.sequence_pub.publish(conversions.json_msg(protocol.action_sequence(
            self.now(), command, steps, source, text,
            self._help.get('stamp') if self._help is not None else None, through)))
        self.sequences_sent += 1

    def _llm_state(self) -> str:
        llm = self.translator.llm
        return 'off' if llm is None else ('failed' if llm.error else
                                          'ready' if llm.ready else 'loading')

    def _diagnose(self):
        state = self._llm_state()
        return [('language model', WARN if state == 'failed' else OK, f'language model {state}',
                 {'state': state, 'sequences_sent': self.sequences_sent})]

    def _report_llm_state(self):
        llm, state = self.translator.llm, self._llm_state()
        if state == self._said_llm_state or state == 'loading':
            return
        self._said_llm_state = state
        if state == 'ready':
            self._feedback('info', '', 'the language model is ready: instructions the parser '
                                       'does not follow are translated by it (and confirmed)')
        elif state == 'failed':
            self._feedback('info', '', f'the language model is unavailable ({llm.error}); '
                                       'the parser alone serves')

    # --- inputs --------------------------------------------------------------------------
    def _on_help(self, msg):
        try:
            self._help = conversions.help_request_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warn(f'help request ignored: {exc}')

    def _view(self):
        """Return the robot's view for grounding, or None (no map, or too old, or malformed)."""
        msg = self._costmap.get()
        if msg is None:
            return None
        age = self.now() - conversions.to_seconds(msg.header.stamp)
        if age > self.config.view_max_age_s:
            return None
        try:
            return conversions.costmap_view(msg)
        except ValueError as exc:
            self.get_logger().warn(f'remove/costmap not used as a view: {exc}')
            return None

    def _on_instruction(self, msg):
        text = msg.data if isinstance(msg.data, str) else ''
        with self._lock:
            pending = self._pending
            if pending is not None and self.now() - pending[2] > self.config.confirm_timeout_s:
                self._pending = pending = None
            if pending is not None and YES_REPLY.match(text):
                self._pending = None
                translation, original, _ = pending
                self._execute(translation, original)
                return
            if pending is not None and NO_REPLY.match(text):
                self._pending = None
                self._feedback('cancelled', text, 'Discarded that plan. Tell me again in other '
                                                  'words.')
                return
        if RESUME_REPLY.match(text):
            # Hand control back to the policy, e.g. after a latched stop.
            self._send('resume', text)
            self._feedback('accepted', text, 'Resuming: the policy drives again.',
                           command='resume', steps=[])
            return
        view = self._view()
        quick = self.parser_only.translate(text, self._previous, view)
        if quick.command in ('stop', 'cancel') and quick.status == 'ok':
            with self._lock:
                self._pending = None
            self._send('cancel', text, source='parser')
            self._feedback('accepted', text, 'Stopping.' if quick.command == 'stop'
                           else 'Cancelled.', command=quick.command, steps=[])
            return
        if quick.status == 'ok':
            self._execute(quick, text)
            return
        try:
            self._queue.put_nowait((text, view))
        except queue.Full:
            self._feedback('rejected', text, 'Too many instructions at once; wait for my '
                                             'answer to the last ones.',
                           error='instruction queue full')

    def _work(self):
        while True:
            item = self._queue.get()
            if item is None:
                return
            text, view = item
            try:
                translation = self.translator.translate(text, self._previous, view)
            except Exception as exc:  # noqa: B902 a translator bug must not kill the worker
                self._feedback('rejected', text, f'internal error: {exc}', error=str(exc))
                continue
            if translation.status == 'confirm':
                with self._lock:
                    self._pending = (translation, text, self.now())
                self._feedback('confirm', text, translation.message, source=translation.source,
                               steps=translation.steps)
            elif translation.status == 'ok':
                self._execute(translation, text)
            else:
                self._feedback('rejected', text, translation.error,
                               error=translation.error, source=translation.source)

    def _execute(self, translation, text):
        if not translation.steps:
            self._feedback('rejected', text, 'That gave no steps to carry out.',
                           error='no steps')
            return
        self._previous = translation.steps
        self._send('execute', text, translation.steps, translation.source or 'parser',
                   translation.through)
        said = translation.message if translation.grounded else \
            self.translator.describe(translation.steps, confirm=False)
        self._feedback('accepted', text, said, source=translation.source,
                       steps=translation.steps)

    def destroy_node(self):
        while True:
            try:
                self._queue.put_nowait(None)
                break
            except queue.Full:
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    pass
        try:
            self.translator.close()
        finally:
            self.readers.destroy()
            super().destroy_node()


def main(args=None):
    run_node(LanguageFeedbackNode, 'language_feedback', args)


if __name__ == '__main__':
    main()
