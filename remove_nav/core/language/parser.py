"""
The deterministic instruction parser: operator text to steps of an action set.

A small compositional grammar, in stages, each its own module:

1. :mod:`tokens`: text to tokens of the :mod:`lexicon`, spelling slips corrected;
2. :mod:`phrases`: numbers with units to amounts and counts, prepositions with the nouns after
   them to places ("through the curtain");
3. :mod:`clauses`: tokens to clauses at sequencing words (then, after that, commas), clauses
   to segments at "and"; a segment is one motion (a verb and/or a direction) with its
   modifiers (an amount with a unit, a count, "a bit", a back-reference);
4. :mod:`distribution`: "each", "alternately", "respectively" give the counts and amounts of
   a clause to its moves;
5. :mod:`resolution` with :mod:`motions`: each segment to steps of the configured action set,
   by what the actions *do* (:mod:`action_grammar`), consecutive steps of one action joined.

A hedge next to an amount ("about 2 m", "2 m or so", "2-ish metres") never changes it. The
parser reports every word it could not account for. Words with no motion meaning (please, now,
the robot) are accounted as filler; so are the nouns of a place named after "through", "past",
"to" ("through the curtain"). A parse that leaves other words over is not trusted.
"""

import math
from typing import List, Optional, Sequence

from remove_nav.core.actions import ActionSet
from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.clauses import read_clauses
from remove_nav.core.language.parse_types import Parse, ParseError, THROUGH_MARK
from remove_nav.core.language.phrases import combine
from remove_nav.core.language.resolution import resolve
from remove_nav.core.language.settings import TranslatorSettings
from remove_nav.core.language.tokens import read_tokens

# Token kinds that make a text worth asking a language model about.
_CUE_KINDS = ('verb', 'dir', 'action', 'amount', 'count', 'small', 'unsupported', 'cancel',
              'ref')


class InstructionParser:
    """
    Parse operator instructions into steps of one action set.

    :param action_set: the actions steps may use; the grammar maps motions to them by what they
        do (unit, velocities, grid moves).
    :param settings: what "a bit" means per unit; the defaults if None.
    """

    def __init__(self, action_set: ActionSet, settings: Optional[TranslatorSettings] = None):
        self.action_set = action_set
        self.settings = settings or TranslatorSettings()
        self.grammar = ActionGrammar.of(action_set, self.settings)
        self.roles = self.grammar.roles
        self.grid = self.grammar.grid

    def parse(self, text: str, previous: Optional[Sequence[dict]] = None) -> Parse:
        """
        Parse one instruction.

        :param text: the operator's words.
        :param previous: the steps of the instruction before, for "do that again" and
            "as many times as before" when this instruction has nothing to refer to.
        """
        tokens, corrections = read_tokens(text, self.grammar)
        tokens = combine(tokens, self.grammar)
        cue = any(t.kind in _CUE_KINDS for t in tokens)
        steps, drafts, command, through = (), (), None, ()
        error, hard = None, False
        try:
            clauses = read_clauses(tokens, self.grammar)
            steps, drafts, command = resolve(clauses, self._usable(previous), self.grammar)
            through = tuple(i for i, step in enumerate(steps) if step.pop(THROUGH_MARK, False))
        except ParseError as exc:
            error, hard = exc.message, exc.hard
        # Read after the clauses: a reference takes in the words it reads on over.
        unexplained = tuple(t.text for t in tokens if t.kind == 'unknown')
        if error is None and not unexplained and not steps and command is None:
            error = ('I found no movement in that; say which way to go and how far '
                     f'(for example {self.example()!r}).')
            hard = not cue
        return Parse(steps=tuple(steps), drafts=tuple(drafts), unexplained=unexplained,
                     error=error, hard=hard, command=command, cue=cue,
                     corrections=tuple(corrections), through=through if error is None else ())

    def _usable(self, previous: Optional[Sequence[dict]]) -> List[dict]:
        """Keep the previous steps of this action set with a positive amount or none."""
        return [s for s in previous or () if isinstance(s, dict)
                and s.get('action') in self.action_set
                and (s.get('amount') is None or (isinstance(s['amount'], (int, float))
                                                 and not isinstance(s['amount'], bool)
                                                 and math.isfinite(s['amount'])
                                                 and s['amount'] > 0))]

    def action_list(self) -> str:
        """Name the actions, for messages: ``'up, right, down and left'``."""
        return self.grammar.action_list()

    def example(self) -> str:
        """Give a short instruction this action set understands, for messages."""
        return self.grammar.example()


__all__ = ['InstructionParser', 'Parse', 'ParseError']
