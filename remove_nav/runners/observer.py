"""
A node that follows a run from outside the stack: the demo's and the lockstep benchmarks' eyes.

It keeps what the run said on its topics (the simulator's status, the mode, help requests,
instructions, feedback and action sequences), so a runner can tell when the run is over and
what happened without reaching into any node.
"""


def follow_run(context, namespace=None):
    """Return a node that follows a run: status, mode, help requests, instructions, steps."""
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    from remove_nav.core.protocol import decode_or_none, Mode, SIM_STATUS_SCHEMA, Topic

    class Observer(Node):
        def __init__(self):
            super().__init__('demo_observer', context=context,
                             **({'namespace': namespace} if namespace else {}))
            self.status, self.mode = None, Mode.IDLE
            self.helps, self.instructions, self.feedback = [], [], []
            self.sequences = []
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(String, Topic.SIM_STATUS, self._status, 10)
            self.create_subscription(String, Topic.STATE, self._state, latched)
            self.create_subscription(String, Topic.HELP_REQUEST, self._help, 10)
            self.create_subscription(String, Topic.INSTRUCTION,
                                     lambda m: self.instructions.append(m.data), 10)
            self.create_subscription(String, Topic.FEEDBACK, self._feedback, 10)
            self.create_subscription(String, Topic.ACTION_SEQUENCE, self._sequence, 10)

        # Anything on the domain may publish here: only what decodes is kept.
        def _sequence(self, msg):
            payload = decode_or_none(msg.data)
            if payload is not None:
                self.sequences.append(payload)

        def _status(self, msg):
            self.status = decode_or_none(msg.data, SIM_STATUS_SCHEMA) or self.status

        def _state(self, msg):
            self.mode = (decode_or_none(msg.data) or {}).get('mode', self.mode)

        def _help(self, msg):
            payload = decode_or_none(msg.data)
            if payload is not None and not payload.get('republished'):
                self.helps.append(payload)

        def _feedback(self, msg):
            payload = decode_or_none(msg.data)
            if payload is not None and payload.get('status') in ('accepted', 'rejected',
                                                                 'confirm'):
                self.feedback.append(payload)

        @property
        def finished(self):
            s = self.status
            return s is not None and (s['goal_reached'] or s['collided'] or s['timed_out'])

    return Observer()
