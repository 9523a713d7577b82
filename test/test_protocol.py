"""
The protocol's decoder: it says why in words and raises nothing but ValueError.

Every node, console and reader decodes with it what anyone on the DDS domain may publish.
"""

import json

import pytest

from remove_nav.core import protocol


@pytest.mark.parametrize('text, why', [
    ('[' * 10000 + ']' * 10000, 'nested more than 32 deep'),
    ('{"a":' * 5000 + '1' + '}' * 5000, 'nested more than 32 deep'),
    ('[' * 20000, 'nested more than 32 deep'),
    ('{"schema": "' + 'x' * 70000 + '"}', 'more than the 65536'),
    ('{not json', 'not JSON'),
    ('\u0000' * 10, 'not JSON'),
    ('[1, 2]', 'expected a JSON object, got list'),
    ('null', 'expected a JSON object, got NoneType'),
    ('{"schema": "remove/state/v1"}', "expected schema 'remove/help_request/v2'"),
])
def test_what_cannot_be_used_is_refused_with_a_reason(text, why):
    with pytest.raises(ValueError, match=why):
        protocol.decode(text, protocol.HELP_REQUEST_SCHEMA)


def test_python_s_parser_would_have_raised_recursion_error_on_the_nested_message():
    # What the bound is for: one such String ended every node that decoded it.
    with pytest.raises(RecursionError):
        json.loads('[' * 10000 + ']' * 10000)


def test_what_the_protocol_sends_comes_back_unchanged():
    help_request = {'schema': protocol.HELP_REQUEST_SCHEMA, 'stamp': 1.5,
                    'reason': 'uncertainty rose', 'pose': {'x': 1.0, 'y': 2.0, 'yaw': 0.5},
                    'message': 'What should I do? [say "go forward {2} m"]' * 50}
    assert protocol.decode(protocol.encode(help_request)) == help_request


def test_brackets_inside_strings_do_not_count_as_nesting():
    text = json.dumps({'message': '[' * 1000 + '{' * 1000, 'list': [[[1]]]})
    assert protocol.decode(text)['list'] == [[[1]]]


def test_nesting_up_to_the_bound_is_read():
    deep = '[' * 31 + '1' + ']' * 31
    assert protocol.decode('{"a": ' + deep + '}')['a'] is not None
    with pytest.raises(ValueError, match='nested'):
        protocol.decode('{"a": [' + deep + ']}')


def test_not_text_at_all_is_refused():
    with pytest.raises(ValueError, match='expected JSON text, got bytes'):
        protocol.decode(b'{}')
