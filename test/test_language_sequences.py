"""
Sequences as people say them, and hedged amounts next to an obstacle's name.

The sequences: alternately, each, respectively, "as many times as", "the same again", and their
misspellings.

Accuracy on ``test/data/instructions_grid_sequences.yaml`` and
``test/data/instructions_scene_hedges.yaml`` is asserted with the parser alone (no language
model); the cases marked ``reject`` must all be refused.
"""

import json

from conftest import REPO
import pytest
from remove_nav.core.actions import load_action_set
from remove_nav.core.language import InstructionParser, LlmReply, Translator
import yaml

DATA = REPO / 'test' / 'data'
PAPER = ('go up and right alternately four times each, then go left the same number of times '
         'that you went up')


def _steps(*pairs):
    return [{'action': a, 'amount': n} for a, n in pairs]


@pytest.fixture(scope='module')
def translators():
    return {name: Translator(load_action_set(name)) for name in ('husky', 'grid')}


class PlausibleLlm:
    """A model that always answers a valid plan: the worst case for a refusal."""

    ready = True
    error = None

    def __init__(self, action_set):
        self.plan = json.dumps([{'action': action_set.names[0], 'amount': 2}])

    def generate(self, text):
        return LlmReply(text=self.plan)


# ---------------------------------------------------------------- labelled sets


@pytest.mark.parametrize('name, action_set, least', [
    ('instructions_grid_sequences.yaml', 'grid', 25),
    ('instructions_scene_hedges.yaml', 'husky', 10),
])
def test_labelled_sequences_and_hedges(name, action_set, least, translators):
    data = yaml.safe_load((DATA / name).read_text())
    assert data['action_set'] == action_set
    cases = [c for c in data['cases'] if not c.get('reject')]
    refusals = [c for c in data['cases'] if c.get('reject')]
    assert len(cases) >= least and refusals
    translator = translators[action_set]
    misses = []
    for case in cases:
        got = translator.translate(case['text'])
        if got.status != 'ok' or got.source != 'parser' or got.steps != _steps(*case['steps']):
            misses.append(f'{case["text"]!r}: {got.status} {got.steps} {got.error}')
    moved = []
    for case in refusals:
        got = translator.translate(case['text'])
        if got.status != 'rejected' or got.steps or not got.error:
            moved.append(f'{case["text"]!r} should be refused, got {got.status} {got.steps}')
    accuracy = 1 - len(misses) / len(cases)
    print(f'\n{name}: parser exact accuracy {accuracy:.1%} ({len(cases) - len(misses)}/'
          f'{len(cases)}), refused {len(refusals) - len(moved)}/{len(refusals)}'
          + ''.join(f'\n  miss {m}' for m in misses + moved))
    assert moved == []
    assert accuracy >= 0.95, '\n'.join(misses)


def test_the_papers_grid_phrasing_is_exact(translators):
    got = translators['grid'].translate(PAPER)
    assert got.status == 'ok' and got.source == 'parser'
    assert got.steps == _steps(*[('up', 1), ('right', 1)] * 4, ('left', 4))


# ---------------------------------------------------------------- sequences


@pytest.mark.parametrize('text, steps', [
    ('go up and right alternately 3 times', [('up', 1), ('right', 1)] * 3),
    ('go up and right alternately 3 times each', [('up', 1), ('right', 1)] * 3),
    ('go left and up twice each', [('left', 2), ('up', 2)]),
    ('go left and up 2 and 3 times respectively', [('left', 2), ('up', 3)]),
    ('go left 2 and up 3 respectively', [('left', 2), ('up', 3)]),
    ('go up twice, then the same again', [('up', 4)]),
    ('go up 3 then left 2 then right as many times as the first move',
     [('up', 3), ('left', 2), ('right', 3)]),
])
def test_counts_are_applied_as_a_person_means_them(text, steps, translators):
    got = translators['grid'].translate(text)
    assert got.status == 'ok' and got.steps == _steps(*steps), (got.steps, got.error)


def test_respectively_pairs_units_and_turns_on_the_husky(translators):
    got = translators['husky'].translate('turn left and right 30 and 45 degrees respectively')
    assert got.steps == _steps(('turn_left', 30), ('turn_right', 45))
    got = translators['husky'].translate('go forward and back 2 and 1 m respectively')
    assert got.steps == _steps(('forward', 2), ('backward', 1))


@pytest.mark.parametrize('typed, word, text', [
    ('alternatly', 'alternately', 'go up and right alternatly 3 times'),
    ('alternatively', 'alternately', 'go up and right alternatively 3 times'),
    ('alternetly', 'alternately', 'go up and right alternetly 3 times'),
    ('respecitvely', 'respectively', 'go up and right 1 and 2 times respecitvely'),
    ('respectivelly', 'respectively', 'go up and right 1 and 2 times respectivelly'),
])
def test_misspellings_are_read_and_reported(typed, word, text, translators):
    got = translators['grid'].translate(text)
    assert got.status == 'ok' and (typed, word) in got.corrections, got
    expected = [('up', 1), ('right', 1)] * 3 if word == 'alternately' \
        else [('up', 1), ('right', 2)]
    assert got.steps == _steps(*expected)


def test_a_word_that_is_no_slip_is_not_corrected(translators):
    got = translators['grid'].translate('go up and right respectfully 1 and 2 times')
    assert got.status == 'rejected' and 'respectfully' in got.unexplained


def test_a_mismatched_respectively_is_refused_naming_the_counts():
    grid = load_action_set('grid')
    for translator in (Translator(grid), Translator(grid, llm=PlausibleLlm(grid))):
        got = translator.translate('go left, up and right 2 and 3 times respectively')
        assert got.status == 'rejected' and got.steps == []
        assert '3 moves' in got.error and '2 amounts' in got.error, got.error
        assert 'left, up, right' in got.error and '2, 3 times' in got.error


@pytest.mark.parametrize('text', [
    'go left and up 3 times respectively',          # one count for two moves
    'go left and up 2, 3 and 4 times respectively',  # more counts than moves
    'go up and right 2 and 3 times each',           # "each" with two counts
    'go up once or twice',                          # a range
])
def test_counts_that_do_not_say_which_move_gets_which_are_refused(text, translators):
    got = translators['grid'].translate(text)
    assert got.status == 'rejected' and got.steps == [] and got.error, got


# ---------------------------------------------------------------- hedges


HEDGED = [
    'drive through the cloth {amount}',
    'go forward {amount} past the crate',
    '{amount} through the curtain',
    'push through the cloth for {amount}',
    'go {amount} forward',
    'go straight through the table cloth, {amount}',
    'drive {amount} through it',
]
HEDGES_BEFORE = ['about', 'roughly', 'around', 'approximately', 'some', '~', 'approx']
HEDGES_AFTER = ['or so', 'give or take', 'more or less', 'or thereabouts']


@pytest.mark.parametrize('amount, unit', [(1, 'm'), (1.5, 'metres'), (2, 'meters'), (3, 'm')])
def test_a_hedge_never_changes_the_amount(amount, unit, translators):
    husky = translators['husky']
    said = [f'{h} {amount} {unit}' for h in HEDGES_BEFORE]
    said += [f'{amount} {unit} {h}' for h in HEDGES_AFTER]
    wrong = []
    for text in (t.format(amount=a) for t in HEDGED for a in said):
        got = husky.translate(text)
        if got.status != 'ok' or got.steps != _steps(('forward', amount)):
            wrong.append(f'{text!r}: {got.status} {got.steps} {got.error}')
    assert wrong == [], '\n'.join(wrong)


@pytest.mark.parametrize('text, steps, through', [
    # The reported bug: the 1 m default of "drive through the cloth" plus the 2 m said.
    ('drive through the cloth, about 2 m more', [('forward', 2)], (0,)),
    ('push through the curtain, 2 m or so more', [('forward', 2)], (0,)),
    ('go through the curtain, roughly another 2 m', [('forward', 2)], (0,)),
    # A distance said before "more" is still added to.
    ('go forward 1 m, then 2 m more', [('forward', 3)], ()),
    ('go forward 1 m, then about 2 m more through the cloth',
     [('forward', 1), ('forward', 2)], (1,)),
    # "right through": straight through, not a right turn.
    ('drive forward roughly 2 m right through the cloth', [('forward', 2)], (0,)),
    ('go forward 2-ish metres through the curtain', [('forward', 2)], (0,)),
])
def test_an_obstacle_named_with_a_hedge_gives_the_amount_said(
        text, steps, through, translators):
    got = translators['husky'].translate(text)
    assert got.status == 'ok' and got.steps == _steps(*steps), (got.steps, got.error)
    assert got.through == through


def test_the_parser_alone_does_not_add_a_default_to_a_continued_drive():
    parser = InstructionParser(load_action_set('husky'))
    for text in ('drive through the curtain and keep going for about 2 m',
                 'go through the cloth, then continue about 2 m'):
        parse = parser.parse(text)
        assert parse.trusted and list(parse.steps) == _steps(('forward', 2)), text
        assert parse.through == (0,)


def test_or_so_after_a_description_of_the_scene(translators):
    got = translators['husky'].translate('the crate is soft, drive 2 m or so through it')
    assert got.status == 'ok' and got.steps == _steps(('forward', 2))


def test_around_is_still_a_half_turn_after_turn(translators):
    husky = translators['husky']
    assert husky.translate('turn around').steps == _steps(('turn_left', 180))
    assert husky.translate('go around 2 m forward, then turn around').steps == \
        _steps(('forward', 2), ('turn_left', 180))


def test_a_range_is_refused_with_the_words_said(translators):
    got = translators['husky'].translate('go forward a metre or two through the curtain')
    assert got.status == 'rejected' and got.steps == []
    assert "'a metre or two'" in got.error and 'say one' in got.error
