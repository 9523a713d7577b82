"""
The application layer: each ``remove-nav <command>`` as a module with ``main(argv)``.

``cli`` dispatches to them; nothing else imports a command (test/test_layout.py), so what a
command and a benchmark or a runner share lives below, in ``runners``, ``bags`` or ``core``.
"""
