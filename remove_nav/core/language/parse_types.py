"""
What the parser's stages hand each other: tokens, amounts, segments, clauses, drafts, the result.

The stages (:mod:`tokens`, :mod:`phrases`, :mod:`clauses`, :mod:`distribution`,
:mod:`resolution`, :mod:`motions`) pass these to each other; what the action set's actions
mean is in :mod:`action_grammar`. None of the stages holds state between two instructions.
"""

import dataclasses
from typing import List, Optional, Tuple

UNIT_NAMES = {'m': 'm', 'deg': 'degrees', 's': 's', 'cells': 'cells'}

MORE_OF_A_COUNT = ('more', 'once more', 'one more time')
"""After a move said with a count ("left three times"), these add to the count; after anything
else they repeat the clause before ("forward 2 m, and once more": 2 m more)."""
THROUGH_WORDS = ('through', 'thru')
"""Path words that say the drive goes through what is there (not past or under it)."""
THROUGH_MARK = '_through'
"""Key of a joined step the person said goes through something; taken out before the end."""


class ParseError(Exception):
    """
    An instruction that cannot be carried out, with the reason for the operator.

    :param hard: True when the words were understood and the answer is no (an action the robot
        does not have, an amount in the wrong unit): no language model is asked then.
    """

    def __init__(self, message: str, hard: bool = True):
        super().__init__(message)
        self.message = message
        self.hard = hard


@dataclasses.dataclass
class Token:
    """One word or phrase of the text, by its kind in :mod:`lexicon` (``'unknown'`` if none)."""

    kind: str
    value: object
    text: str


@dataclasses.dataclass
class Amount:
    """A number with a unit as said: ``value`` in ``dim`` units times ``factor``."""

    value: float
    dim: Optional[str]
    factor: float
    text: str
    turn: bool = False


@dataclasses.dataclass
class Segment:
    """One motion of a clause and its modifiers, before it is resolved to actions."""

    verb: Optional[str] = None
    verb_text: str = ''
    dirs: List[Tuple[str, str]] = dataclasses.field(default_factory=list)
    action: Optional[str] = None
    amounts: List[Amount] = dataclasses.field(default_factory=list)
    counts: List[Tuple[int, str]] = dataclasses.field(default_factory=list)
    small: bool = False
    ref: Optional[Tuple[str, Optional[str], Optional[str], str]] = None
    more: bool = False
    dest: Optional[str] = None
    path: Optional[str] = None
    cancel: bool = False
    words: List[str] = dataclasses.field(default_factory=list)

    @property
    def has_head(self) -> bool:
        return bool(self.verb or self.dirs or self.action
                    or any(a.turn for a in self.amounts))

    @property
    def has_modifier(self) -> bool:
        return bool(self.amounts or self.counts or self.small or self.ref)

    @property
    def text(self) -> str:
        return ' '.join(self.words)


@dataclasses.dataclass
class Clause:
    """
    The segments between two sequencing words.

    :param each: "twice each": the count of the last segment goes to every segment.
    :param alternate: "alternately 3 times": the segments in turn, the last count is rounds.
    :param respective: "2 and 3 times respectively": the amounts go to the moves in order.
    :param opener: the sequencing words before the clause (``','``, ``'then'``...).
    """

    segments: List[Segment] = dataclasses.field(default_factory=list)
    each: bool = False
    alternate: bool = False
    respective: bool = False
    opener: str = ''

    @property
    def distributes(self) -> bool:
        return self.each or self.alternate or self.respective

    @property
    def listed(self) -> bool:
        """Tell whether only commas open it: "left, up and right" is one list in pieces."""
        return bool(self.opener) and not self.opener.replace(',', '').strip()

    @property
    def bare(self) -> bool:
        """Tell whether it is moves only, with no modifier ("go up", "left and right")."""
        return not self.distributes and all(
            s.has_head and not s.has_modifier and not s.cancel and not s.more and not s.dest
            for s in self.segments)


@dataclasses.dataclass
class Draft:
    """
    One step as said, before consecutive steps of the same action are joined.

    :param default: the amount is the action's default: the person said none.
    """

    action: str
    amount: float
    count: float
    text: str
    default: bool = False
    times: int = 1
    """How many times the move was said to be made ("left three times": 3)."""


@dataclasses.dataclass(frozen=True)
class Parse:
    """
    What the parser made of an instruction.

    :param steps: joined steps ``{'action', 'amount'}``, amounts in the action's unit.
    :param drafts: the steps as said, before joining (each amount is checked on its own).
    :param unexplained: words the parser could not account for, in order.
    :param error: why the instruction cannot be carried out, or None.
    :param hard: the error stands whatever a language model would say.
    :param command: ``'stop'`` for a bare stop, ``'cancel'`` for cancel, else None.
    :param cue: the text has at least one motion word (worth asking a language model about).
    :param corrections: ``(as typed, read as)`` spelling corrections made.
    :param through: indices of the steps the person said go through something ("drive
        through the cloth", "push through"): the robot's stop does not hold them back.
    """

    steps: Tuple[dict, ...]
    drafts: Tuple[Draft, ...]
    unexplained: Tuple[str, ...]
    error: Optional[str] = None
    hard: bool = False
    command: Optional[str] = None
    cue: bool = False
    corrections: Tuple[Tuple[str, str], ...] = ()
    through: Tuple[int, ...] = ()

    @property
    def trusted(self) -> bool:
        """Tell whether every word was accounted for and there is no error."""
        return not self.unexplained and self.error is None


def says_through(seg: Segment) -> bool:
    """Tell whether the segment's path goes through: "drive through the cloth", "push through"."""
    words = ' '.join(filter(None, (seg.path, seg.verb_text))).lower().split()
    return any(w in THROUGH_WORDS for w in words)


def number_text(value: float) -> str:
    """Write a number as a person reads it: ``2`` not ``2.0``."""
    return f'{value:g}'


def plural(n: int, word: str) -> str:
    """Write ``n word`` or ``n words``, for messages."""
    return f'{n} {word}' if n == 1 else f'{n} {word}s'


def unit_word(value: float, unit: str) -> str:
    """Name an action's unit for ``value`` of it: ``'cell'``, ``'degrees'``, ``'m'``."""
    if unit == 'cells':
        return 'cell' if value == 1 else 'cells'
    if unit == 'deg':
        return 'degree' if value == 1 else 'degrees'
    return UNIT_NAMES.get(unit, unit)
