"""The whole replies the language node answers before parsing: yes, no, resume."""

import pytest

from remove_nav.core.language.lexicon import NO_REPLY, RESUME_REPLY, YES_REPLY


@pytest.mark.parametrize('text', ['yes', 'Yes please!', ' ok. ', "that's right", 'go ahead',
                                  'CONFIRMED', 'do it'])
def test_a_yes_in_any_of_its_forms_confirms(text):
    assert YES_REPLY.match(text)
    assert not NO_REPLY.match(text) and not RESUME_REPLY.match(text)


@pytest.mark.parametrize('text', ['no', 'Nope.', "that's wrong", 'thats wrong', 'discard'])
def test_a_no_discards(text):
    assert NO_REPLY.match(text)
    assert not YES_REPLY.match(text)


@pytest.mark.parametrize('text', ['resume', 'Continue.', 'carry on', 'you can go now',
                                  'drive on yourself'])
def test_resume_words_hand_control_back(text):
    assert RESUME_REPLY.match(text)


@pytest.mark.parametrize('text', ['yes, go left', 'ok turn around', 'no, go right',
                                  'continue 2 m', 'go on for 3 m', 'resume and go left'])
def test_a_reply_with_an_instruction_in_it_is_an_instruction(text):
    # Matched against all of the text: the instruction goes to the parser, not as a reply.
    assert not YES_REPLY.match(text)
    assert not NO_REPLY.match(text)
    assert not RESUME_REPLY.match(text)
