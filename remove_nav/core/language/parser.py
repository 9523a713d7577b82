"""
The deterministic instruction parser: operator text to steps of an action set.

A small compositional grammar. Text is split into tokens (:mod:`lexicon`), tokens into clauses
at sequencing words (then, after that, commas), clauses into segments at "and"; a segment is one
motion (a verb and/or a direction) with its modifiers (an amount with a unit, a count, "a bit",
a back-reference). Each segment resolves to steps of the configured action set by what the
actions *do* (their unit and velocities or grid moves), not by their names, so an action set
read from YAML gets the same grammar.

Consecutive steps of the same action are joined into one, amounts added ("go left twice" and
"left, left" are both ``left 2``); the action set's per-step limit then applies to the joined
step, so a limit cannot be dodged by saying a move in pieces.

Counts go to the moves of a clause as a person means them: "each" gives every move the count,
"alternately" / "in turn" repeats the moves in turn (the count is the number of rounds),
"respectively" pairs the amounts with the moves in order and is refused when their numbers
differ. Such a clause takes in the bare moves listed before it with commas ("go left, up and
right twice each"). "The same again" repeats the clause before it, a list said with commas
counting as one; "as many times as the first move" counts the first. A hedge next to an amount
("about 2 m", "2 m or so", "2-ish metres") never changes it, and a drive said with no distance
and then continued ("drive through the cloth, about 2 m more") goes the distance said, not its
default plus that.

The parser reports every word it could not account for. Words with no motion meaning (please,
now, the robot) are accounted as filler; so are the nouns of a place named after "through",
"past", "to" ("through the curtain"). A parse that leaves other words over is not trusted.
"""

import dataclasses
import math
import re
from typing import List, Optional, Sequence, Tuple

from remove_nav.core.actions import ActionSet
from remove_nav.core.language import lexicon
from remove_nav.core.language.settings import TranslatorSettings
from remove_nav.core.language.validation import tidy_amount

_TOKEN_RE = re.compile(
    r'(?P<num>(?<![\w.])-?\d+(?:\.\d+)?|\d+(?:\.\d+)?)(?P<unit>[a-z]+)?'
    r'|(?P<word>[a-z]+)|(?P<punct>[,;.!?:]+)|(?P<other>\S)')
_HYPHEN_RE = re.compile(r'(?<=[a-z])[-_/](?=[a-z])')
# "2ish", "2 m-ish", "2-ish metres": a hedge, read as the word "ish" (a filler).
_ISH_RE = re.compile(r'(?:(?<=\d)|-)ish\b')

UNIT_NAMES = {'m': 'm', 'deg': 'degrees', 's': 's', 'cells': 'cells'}
_DIMENSION_NAMES = {'length': 'a distance', 'angle': 'an angle', 'time': 'a time',
                    'cells': 'a number of cells', 'steps': 'a number of steps',
                    'turns': 'a number of turns'}
# How an unsupported word reads in "I cannot ...".
_SAID = {'diagonally': 'go diagonally', 'diagonal': 'go diagonally',
         'sideways': 'go sideways', 'sidestep': 'step sideways', 'upstairs': 'go upstairs',
         'downstairs': 'go downstairs', 'stairs': 'take stairs', 'elevator': 'take a lift',
         'circle': 'drive in circles', 'circles': 'drive in circles', 'loop': 'drive loops',
         'pick': 'pick things up', 'grab': 'grab things', 'lift': 'lift things',
         'drop': 'drop things', 'push': 'push things', 'pull': 'pull things',
         'open': 'open things', 'close': 'close things', 'flying': 'fly', 'flies': 'fly',
         'jumps': 'jump', 'jumping': 'jump'}

# Hedges said between a number and its unit ("2-ish m", "2 or so metres"), passed over.
_NUMBER_HEDGES = ('ish', 'or so')

# "left 90" with no unit means degrees from this value up; below it the parser asks.
_BARE_ANGLE_MIN = 15.0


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


_PRONOUNS = ('it', 'that', 'this', 'them', 'there')
MORE_OF_A_COUNT = ('more', 'once more', 'one more time')
"""After a move said with a count ("left three times"), these add to the count; after anything
else they repeat the clause before ("forward 2 m, and once more": 2 m more)."""
THROUGH_WORDS = ('through', 'thru')
"""Path words that say the drive goes through what is there (not past or under it)."""
_THROUGH = '_through'


def _says_through(seg) -> bool:
    """"Drive through the cloth", "push through": the segment's path goes through."""
    words = ' '.join(filter(None, (seg.path, seg.verb_text))).lower().split()
    return any(w in THROUGH_WORDS for w in words)


@dataclasses.dataclass
class Token:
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
        """Opened by commas only: "left, up and right" is one list said in pieces."""
        return bool(self.opener) and not self.opener.replace(',', '').strip()

    @property
    def bare(self) -> bool:
        """Moves only, no amounts and no other modifier ("go up", "left and right")."""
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
        """Every word accounted for and no error."""
        return not self.unexplained and self.error is None


def _one_edit_apart(a: str, b: str) -> bool:
    """True when ``a`` becomes ``b`` by one substitution, insertion, deletion or swap."""
    return _edits_apart(a, b, 1) is not None


def _edits_apart(a: str, b: str, limit: int) -> Optional[int]:
    """
    How many substitutions, insertions, deletions or swaps of neighbours make ``a`` into
    ``b`` (optimal string alignment distance), when that is 1 to ``limit``; else None.
    """
    la, lb = len(a), len(b)
    if abs(la - lb) > limit or a == b:
        return None
    before, row = None, list(range(lb + 1))
    for i in range(1, la + 1):
        current = [i] + [0] * lb
        for j in range(1, lb + 1):
            cost = a[i - 1] != b[j - 1]
            current[j] = min(row[j] + 1, current[j - 1] + 1, row[j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                current[j] = min(current[j], before[j - 2] + 1)
        if min(current) > limit:
            return None
        before, row = row, current
    return row[lb] if row[lb] <= limit else None


# Words this long may have two slips ("alternetly", "alternativly"); shorter ones one.
_TWO_SLIPS_LENGTH = 9


def _correct(word: str, kinds: Sequence[str]) -> Optional[str]:
    """The one lexicon word ``word`` is a slip of, or None (ambiguous or no match)."""
    if len(word) < 4 or word in lexicon.REF_TAIL:
        return None
    matches = {}
    for t in lexicon.FUZZY_TARGETS:
        if t[0] == word[0] and _kind_of(t) in kinds:
            limit = 2 if min(len(word), len(t)) >= _TWO_SLIPS_LENGTH else 1
            distance = _edits_apart(word, t, limit)
            if distance is not None:
                matches[t] = distance
    meanings = {lexicon.WORDS.get(t, ('num', t)) for t in matches}
    # Reported as the nearest word: "alternatly" reads as "alternately", not "alternate".
    return min(matches, key=lambda t: (matches[t], t)) if len(meanings) == 1 else None


def _kind_of(word: str) -> str:
    if word in lexicon.NUMBER_WORDS or word in lexicon.TENS_WORDS:
        return 'num'
    return lexicon.WORDS[word][0]


def _fmt(value: float) -> str:
    return f'{value:g}'


def _plural(n: int, word: str) -> str:
    return f'{n} {word}' if n == 1 else f'{n} {word}s'


def _unit_word(value: float, unit: str) -> str:
    if unit == 'cells':
        return 'cell' if value == 1 else 'cells'
    if unit == 'deg':
        return 'degree' if value == 1 else 'degrees'
    return UNIT_NAMES.get(unit, unit)


def _number_run(words: Sequence[str], i: int) -> Tuple[Optional[float], int]:
    """Read number words from ``words[i]`` ("one hundred and eighty"); return (value, next)."""
    total, current, j, seen = 0.0, 0.0, i, False
    last = None
    while j < len(words):
        w = words[j]
        if w in lexicon.NUMBER_WORDS:
            if last in ('unit', 'teen'):
                break
            current += lexicon.NUMBER_WORDS[w]
            last = 'teen' if lexicon.NUMBER_WORDS[w] >= 10 else 'unit'
        elif w in lexicon.TENS_WORDS:
            if last in ('unit', 'teen', 'tens'):
                break
            current += lexicon.TENS_WORDS[w]
            last = 'tens'
        elif w == 'hundred' and seen and last != 'hundred':
            total += max(current, 1.0) * 100
            current = 0.0
            last = 'hundred'
        elif (w == 'and' and last == 'hundred' and j + 1 < len(words)
              and (words[j + 1] in lexicon.NUMBER_WORDS or words[j + 1] in lexicon.TENS_WORDS)):
            j += 1
            continue
        else:
            break
        seen = True
        j += 1
    if not seen:
        return None, i
    return total + current, j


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
        self.roles = _roles(action_set)
        self._action_phrases = {}
        named = set(self.roles.values())
        for action in action_set.actions:
            if action.name not in named:
                words = tuple(w for w in re.split(r'[\s_\-]+', action.name.lower()) if w)
                if words:
                    self._action_phrases.setdefault(words[0], []).append((words, action.name))
        for first in self._action_phrases:
            self._action_phrases[first].sort(key=lambda item: -len(item[0]))
        self.grid = any(r in self.roles for r in ('up', 'down', 'left', 'right')) \
            and 'turn_left' not in self.roles and 'turn_right' not in self.roles

    # ---------------------------------------------------------------- public

    def parse(self, text: str, previous: Optional[Sequence[dict]] = None) -> Parse:
        """
        Parse one instruction.

        :param text: the operator's words.
        :param previous: the steps of the instruction before, for "do that again" and
            "as many times as before" when this instruction has nothing to refer to.
        """
        tokens, corrections = self._tokens(text)
        cue = any(t.kind in ('verb', 'dir', 'action', 'amount', 'count', 'small',
                             'unsupported', 'cancel', 'ref') for t in tokens)
        previous = [s for s in previous or () if isinstance(s, dict)
                    and s.get('action') in self.action_set
                    and (s.get('amount') is None or (isinstance(s['amount'], (int, float))
                                                     and not isinstance(s['amount'], bool)
                                                     and math.isfinite(s['amount'])
                                                     and s['amount'] > 0))]
        steps, drafts, command, through = (), (), None, ()
        error, hard = None, False
        try:
            clauses = self._clauses(tokens)
            steps, drafts, command = self._resolve(clauses, previous)
            through = tuple(i for i, step in enumerate(steps) if step.pop(_THROUGH, False))
        except ParseError as exc:
            error, hard = exc.message, exc.hard
        unexplained = tuple(t.text for t in tokens if t.kind == 'unknown')
        if error is None and not unexplained and not steps and command is None:
            error = ('I found no movement in that; say which way to go and how far '
                     f'(for example {self.example()!r}).')
            hard = not cue
        return Parse(steps=tuple(steps), drafts=tuple(drafts), unexplained=unexplained,
                     error=error, hard=hard, command=command, cue=cue,
                     corrections=tuple(corrections), through=through if error is None else ())

    def action_list(self) -> str:
        """The action names, for messages: ``'up, right, down and left'``."""
        names = [n.replace('_', ' ') for n in self.action_set.names]
        return names[0] if len(names) == 1 else ', '.join(names[:-1]) + ' and ' + names[-1]

    # ---------------------------------------------------------------- tokens

    def _tokens(self, text: str) -> Tuple[List[Token], List[Tuple[str, str]]]:
        text = text.lower().replace('\u2019', "'").replace('\u2212', '-')
        text = text.replace("'", '').replace('\u00b0', ' deg ')
        text = _HYPHEN_RE.sub(' ', _ISH_RE.sub(' ish', text))
        raw = []
        for m in _TOKEN_RE.finditer(text):
            if m.group('num') is not None:
                raw.append(('num', float(m.group('num')), m.group('num')))
                if m.group('unit'):
                    raw.append(('word', m.group('unit'), m.group('unit')))
            elif m.group('word') is not None:
                raw.append(('word', m.group('word'), m.group('word')))
            elif m.group('punct') is not None:
                raw.append(('punct', None, m.group('punct')))
            else:
                raw.append(('word', m.group('other'), m.group('other')))
        words = [r[1] if r[0] == 'word' else None for r in raw]
        tokens, corrections = [], []
        negate = False
        i = 0
        while i < len(raw):
            kind, value, surface = raw[i]
            if kind == 'word' and value in ('minus', 'negative') and i + 1 < len(raw) \
                    and (raw[i + 1][0] == 'num' or _number_run(words, i + 1)[0] is not None):
                negate = True
                i += 1
                continue
            if kind == 'num':
                tokens.append(Token('num', -value if negate else value,
                                    ('minus ' if negate else '') + surface))
                negate = False
                i += 1
                continue
            if kind == 'punct':
                tokens.append(Token('seq', None, surface))
                i += 1
                continue
            match = self._phrase_at(words, i)
            if match is not None:
                length, spec = match
                surface = ' '.join(words[i:i + length])
                specs = spec if isinstance(spec[0], tuple) else (spec,)
                for k, v in specs:
                    tokens.append(Token(k, v, surface))
                i += length
                continue
            number, j = _number_run(words, i)
            if number is not None:
                tokens.append(Token('num', -number if negate else number,
                                    ('minus ' if negate else '') + ' '.join(words[i:j])))
                negate = False
                i = j
                continue
            spec = lexicon.WORDS.get(value)
            if spec is not None:
                tokens.append(Token(spec[0], spec[1], value))
            else:
                tokens.append(Token('unknown', None, value))
            i += 1
        self._correct_slips(tokens, corrections)
        return self._combine(tokens), corrections

    def _phrase_at(self, words, i):
        first = words[i]
        for phrase, name in self._action_phrases.get(first, ()):
            if tuple(words[i:i + len(phrase)]) == phrase:
                return len(phrase), ('action', name)
        for phrase, spec in lexicon.PHRASES_BY_FIRST.get(first, ()):
            if tuple(words[i:i + len(phrase)]) == phrase:
                return len(phrase), spec
        return None

    @staticmethod
    def _correct_slips(tokens: List[Token], corrections: list):
        for n, tok in enumerate(tokens):
            if tok.kind != 'unknown':
                continue
            after_prep = n > 0 and tokens[n - 1].kind in ('prep', 'det')
            # After "past the", a slip is far more likely a place name ("wall", not "walk").
            kinds = ('dir',) if after_prep else lexicon.FUZZY_KINDS + ('num',)
            word = _correct(tok.text, kinds)
            if word is None:
                continue
            corrections.append((tok.text, word))
            if word in lexicon.NUMBER_WORDS:
                tokens[n] = Token('num', float(lexicon.NUMBER_WORDS[word]), tok.text)
            elif word in lexicon.TENS_WORDS:
                tokens[n] = Token('num', float(lexicon.TENS_WORDS[word]), tok.text)
            else:
                kind, value = lexicon.WORDS[word]
                tokens[n] = Token(kind, value, tok.text)

    def _combine(self, tokens: List[Token]) -> List[Token]:
        """Numbers with units become amounts or counts; places after prepositions, fillers."""
        out: List[Token] = []
        n = 0
        while n < len(tokens):
            tok = tokens[n]
            nxt = tokens[n + 1] if n + 1 < len(tokens) else None
            if tok.kind == 'unknown' and tok.text == 'or' and out \
                    and out[-1].kind in ('amount', 'count') and nxt is not None \
                    and nxt.kind in ('num', 'count'):
                # "a metre or two", "2 or 3 times", "once or twice": two amounts, not one.
                said = out[-1].value.text if out[-1].kind == 'amount' else out[-1].text
                said = f'{said} or {nxt.text}'
                n += 2
                if n < len(tokens) and tokens[n].kind == 'unit':
                    said += ' ' + tokens[n].text
                    n += 1
                out.append(Token('range', None, said))
                continue
            if tok.kind == 'dir' and tok.text == 'right' and not self.grid and nxt is not None \
                    and nxt.kind == 'prep' and nxt.text in THROUGH_WORDS \
                    and not (out and out[-1].kind == 'verb' and out[-1].value in ('turn', 'veer')):
                # "Drive right through the cloth": right as in straight, not a turn.
                out.append(Token('filler', None, tok.text))
                n += 1
                continue
            if tok.kind == 'det' and tok.text in ('a', 'an') and nxt is not None \
                    and nxt.kind == 'unit' and nxt.value[0] != 'times':
                tok = Token('num', 1.0, tok.text)
            if tok.kind == 'more' and tok.text == 'another' and nxt is not None \
                    and nxt.kind == 'unit' and nxt.value[0] not in ('times', 'steps'):
                # "another metre": one more.
                out.append(tok)
                tok = Token('num', 1.0, tok.text)
            if tok.kind == 'num':
                value, text = tok.value, tok.text
                while nxt is not None and nxt.kind == 'filler' and nxt.text in _NUMBER_HEDGES \
                        and n + 2 < len(tokens) and tokens[n + 2].kind == 'unit':
                    # "2-ish metres", "2 or so m": the hedge never changes the amount.
                    n += 1
                    nxt = tokens[n + 1]
                if nxt is not None and nxt.kind == 'det' and nxt.text in ('a', 'an') \
                        and n + 2 < len(tokens) and tokens[n + 2].kind == 'unit':
                    text += ' ' + nxt.text
                    n += 1
                    nxt = tokens[n + 1]
                if nxt is not None and nxt.kind == 'and' and n + 3 < len(tokens) \
                        and tokens[n + 2].text in ('a', 'an') \
                        and tokens[n + 3].kind == 'num' and tokens[n + 3].value == 0.5:
                    value += 0.5
                    text += ' and a half'
                    n += 3
                    nxt = tokens[n + 1] if n + 1 < len(tokens) else None
                if nxt is not None and nxt.kind == 'more':
                    after = tokens[n + 2] if n + 2 < len(tokens) else None
                    if after is not None and after.kind == 'unit':
                        out.append(Token('more', None, nxt.text))
                        text += ' ' + nxt.text
                        n += 1
                        nxt = after
                if nxt is not None and nxt.kind == 'unit':
                    dim, factor = nxt.value
                    if dim == 'times':
                        out.append(Token('count', value, f'{text} {nxt.text}'))
                    else:
                        out.append(Token('amount', Amount(value, dim, factor,
                                                          f'{text} {nxt.text}'), ''))
                    n += 2
                    continue
                if out and out[-1].kind == 'unit' and out[-1].value[0] == 'times' \
                        and out[-1].text == 'x':
                    out[-1] = Token('count', value, f'x{text}')
                    n += 1
                    continue
                out.append(Token('amount', Amount(value, None, 1.0, text), ''))
                n += 1
                continue
            if tok.kind == 'unit':
                if tok.value[0] == 'steps':
                    out.append(Token('verb', 'move', tok.text))
                elif tok.value[0] == 'times' and tok.text == 'x' and nxt is not None \
                        and nxt.kind == 'num':
                    out.append(tok)
                else:
                    out.append(Token('stray_unit', tok.value, tok.text))
                n += 1
                continue
            if tok.kind == 'angle':
                out.append(Token('amount', Amount(tok.value, 'angle', 1.0, tok.text,
                                                  turn=True), ''))
                n += 1
                continue
            if tok.kind == 'prep':
                m = n + 1
                while m < len(tokens) and tokens[m].kind in ('det', 'filler'):
                    m += 1
                place = []
                while m < len(tokens) and (
                        tokens[m].kind == 'unknown'
                        or (place and tokens[m].kind in ('det', 'prep')
                            and m + 1 < len(tokens)
                            and tokens[m + 1].kind in ('unknown', 'det'))):
                    place.append(m)
                    m += 1
                if any(tokens[p].kind == 'unknown' for p in place):
                    words = ' '.join(t.text for t in tokens[n:m])
                    out.append(Token('place', tok.value, words))
                    n = m
                    continue
                if tok.value is False and n + 1 < len(tokens) \
                        and tokens[n + 1].text in _PRONOUNS:
                    # "Drive through it": a path through what is there, as "through the cloth".
                    out.append(Token('place', False, f'{tok.text} {tokens[n + 1].text}'))
                    n += 2
                    continue
                out.append(Token('filler', None, tok.text))
                n += 1
                continue
            out.append(tok)
            n += 1
        return out

    # ---------------------------------------------------------------- clauses

    def _clauses(self, tokens: List[Token]) -> List[Clause]:
        clauses = [Clause()]
        seg = Segment()
        opener: List[str] = []

        def close():
            nonlocal seg
            if seg.has_head or seg.has_modifier or seg.cancel or seg.dest or seg.more:
                clauses[-1].segments.append(seg)
            elif seg.path and not clauses[-1].segments and clauses[-1].listed \
                    and len(clauses) > 1:
                # "drive forward 2 m, right through the cloth": the path of that drive.
                before = clauses[-2].segments[-1]
                before.path = before.path or seg.path
                before.words += seg.words
            seg = Segment()

        n = 0
        while n < len(tokens):
            tok = tokens[n]
            kind = tok.kind
            if kind == 'seq':
                close()
                if clauses[-1].segments:
                    opener = []
                    clauses.append(Clause())
                opener.append(tok.text)
                clauses[-1].opener = ' '.join(opener)
            elif kind == 'and':
                close()
            elif kind == 'neg':
                said = {'dont': "don't", 'doesnt': "doesn't", 'cant': "can't",
                        'shouldnt': "shouldn't"}.get(tok.text, tok.text)
                raise ParseError(
                    f"I do not act on instructions that say what not to do ('{said}'); "
                    'tell me what to do instead.')
            elif kind == 'unsupported':
                raise ParseError(self._unsupported(tok.text))
            elif kind == 'verb':
                if seg.has_head and not self._verb_fits(seg, tok):
                    close()
                seg.verb, seg.verb_text = tok.value, tok.text
                seg.words.append(tok.text)
            elif kind in ('dir', 'action'):
                if seg.has_head and not self._dir_fits(seg, tok):
                    close()
                if kind == 'dir':
                    seg.dirs.append((tok.value, tok.text))
                else:
                    seg.action = tok.value
                seg.words.append(tok.text)
            elif kind == 'amount':
                amount = tok.value
                if amount.turn and seg.has_head and seg.amounts:
                    close()
                elif not amount.turn and seg.has_head and (seg.amounts or seg.counts) \
                        and self._head_follows(tokens, n):
                    close()
                seg.amounts.append(amount)
                seg.words.append(amount.text)
            elif kind == 'count':
                if seg.has_head and seg.counts and self._head_follows(tokens, n):
                    close()
                seg.counts.append((int(tok.value) if float(tok.value).is_integer()
                                   else tok.value, tok.text))
                seg.words.append(tok.text)
            elif kind == 'small':
                seg.small = True
                seg.words.append(tok.text)
            elif kind == 'more':
                seg.more = True
            elif kind == 'ref':
                n = self._read_ref(tokens, n, seg)
                continue
            elif kind == 'each':
                clauses[-1].each = True
            elif kind == 'alternate':
                clauses[-1].alternate = True
            elif kind == 'respective':
                clauses[-1].respective = True
            elif kind == 'range':
                raise ParseError(f'{tok.text!r} gives two amounts; say one (for example '
                                 f'{self.example()!r}).', hard=False)
            elif kind == 'cancel':
                close()
                seg.cancel = True
                seg.words.append(tok.text)
                close()
            elif kind == 'place':
                if tok.value:
                    seg.dest = tok.text
                else:
                    seg.path = tok.text
                seg.words.append(tok.text)
            elif kind == 'stray_unit':
                raise ParseError(
                    f'I found {tok.text!r} without a number; say how many '
                    f'(for example "2 {tok.text}").', hard=False)
            n += 1
        close()
        last = clauses[-1]
        if not last.segments and len(clauses) > 1:
            # "go up and right 3 times, alternately": the word after the list is about it.
            before = clauses[-2]
            before.each |= last.each
            before.alternate |= last.alternate
            before.respective |= last.respective
        return [c for c in clauses if c.segments]

    @staticmethod
    def _head_follows(tokens: List[Token], n: int) -> bool:
        """A motion word comes after ``tokens[n]`` before the clause or segment ends."""
        for tok in tokens[n + 1:]:
            if tok.kind in ('seq', 'and'):
                return False
            if tok.kind in ('dir', 'verb', 'action'):
                return True
        return False

    @staticmethod
    def _verb_fits(seg: Segment, tok: Token) -> bool:
        if tok.value == 'stop' or seg.verb == 'stop':
            return False
        if seg.verb is None:
            # "a left turn", "left turn": the verb after its direction.
            return tok.value == 'turn' and not seg.has_modifier
        if seg.dirs or seg.has_modifier:
            return False
        # "turn to face left"; "go turn left": a general verb made specific.
        return seg.verb == tok.value or (
            seg.verb in ('move', 'advance') and tok.value in ('turn', 'veer', 'reverse'))

    @staticmethod
    def _dir_fits(seg: Segment, tok: Token) -> bool:
        if seg.action is not None or seg.verb == 'stop':
            return False
        if not seg.dirs:
            return True
        if seg.has_modifier and not seg.verb:
            return False
        have = {d for d, _ in seg.dirs}
        new = tok.value
        if new in have:
            # "straight ahead" is one move; "up up up" is three.
            return tok.text not in {t for _, t in seg.dirs}
        pair = have | {new}
        if 'back' in pair and len(pair) == 2:
            return True
        if pair in ({'forward', 'left'}, {'forward', 'right'}, {'around', 'left'},
                    {'around', 'right'}):
            return not seg.has_modifier
        return False

    def _read_ref(self, tokens: List[Token], n: int, seg: Segment) -> int:
        tok = tokens[n]
        kind = tok.value
        words = [tok.text]
        target_dir, target_verb = None, None
        m = n + 1
        # "the same as you went up" reads on; "the same to the right" is a move of its own.
        if kind in ('count', 'amount') or (
                kind == 'same' and m < len(tokens) and tokens[m].text == 'as'):
            while m < len(tokens):
                t = tokens[m]
                if t.kind == 'dir' and target_dir is None:
                    target_dir = t.value
                elif t.kind == 'verb' and target_verb is None and target_dir is None \
                        and t.value != 'stop':
                    target_verb = t.value
                elif t.kind in ('filler', 'det') or (
                        t.kind in ('prep', 'unknown', 'verb', 'stray_unit')
                        and t.text in lexicon.REF_TAIL):
                    pass
                else:
                    break
                if t.kind == 'unknown':
                    t.kind = 'filler'
                words.append(t.text)
                m += 1
        if seg.ref is not None:
            if kind in ('repeat', 'same') and seg.ref[0] in ('repeat', 'same'):
                # "do the same again": one reference.
                return m
            raise ParseError(f'I found two references in {seg.text!r}; say it more simply.',
                             hard=False)
        seg.ref = (kind, target_dir, target_verb, ' '.join(words))
        seg.words.append(' '.join(words))
        return m

    # ---------------------------------------------------------------- resolution

    def _resolve(self, clauses: List[Clause], previous: Sequence[dict]):
        for clause in clauses:
            for seg in clause.segments:
                if seg.ref is not None and seg.ref[0] == 'same':
                    # "then right the same": the same amount; "then the same": again.
                    seg.ref = ('amount' if seg.has_head else 'repeat',) + seg.ref[1:]
        merged_clauses: List[Clause] = []
        for clause in self._gather(clauses, respective=True):
            if merged_clauses and self._modifier_only(clause):
                target = merged_clauses[-1]
                if clause.respective or target.respective:
                    # "go left 2 and up, 3 times respectively": the amounts stay in order.
                    target.segments += clause.segments
                else:
                    last = target.segments[-1]
                    for s in clause.segments:
                        self._attach(last, s)
                target.each |= clause.each
                target.alternate |= clause.alternate
                target.respective |= clause.respective
                continue
            merged_clauses.append(clause)
        merged_clauses = self._gather(merged_clauses, respective=False)

        if len(merged_clauses) == 1 and len(merged_clauses[0].segments) == 1 \
                and merged_clauses[0].segments[0].verb == 'stop' \
                and not merged_clauses[0].segments[0].has_modifier and 'stop' not in self.roles:
            return [], [], 'stop'
        steps: List[dict] = []
        counts: List[float] = []
        drafts: List[Draft] = []
        last_clause: List[Draft] = []
        last_segment: List[Draft] = []
        cancelled = False
        for clause in merged_clauses:
            listed = clause.listed
            produced: List[Draft] = []
            for group in self._expand(clause):
                for seg in group:
                    # "Repeat that" after "and" repeats the move before it, not the clause.
                    before = last_clause if not produced else last_segment
                    if seg.cancel:
                        steps.clear()
                        counts.clear()
                        drafts.clear()
                        produced = []
                        cancelled = True
                        continue
                    history = (steps, counts, previous)
                    if seg.ref is not None and seg.ref[0] in ('repeat', 'repeat_all') \
                            and not seg.has_head:
                        new = self._repeat(seg, before, drafts, previous)
                    elif not seg.has_head and seg.more and seg.counts:
                        seg.ref = ('repeat', None, None, 'more')
                        new = self._repeat(seg, before, drafts, previous)
                    else:
                        new = self._segment_steps(seg, history)
                    inherited = False
                    if self._continues(seg, new, drafts):
                        # "Drive through the cloth, about 2 m more": the 2 m is how far that
                        # drive goes, not 2 m after a made-up default one.
                        said = drafts.pop()
                        if produced and produced[-1] is said:
                            produced.pop()
                        inherited = steps[-1].get(_THROUGH, False)
                        steps[-1]['amount'] -= said.amount
                        counts[-1] -= said.count
                        if steps[-1]['amount'] <= 1e-9:
                            steps.pop()
                            counts.pop()
                        new = [dataclasses.replace(new[0], text=f'{said.text} {new[0].text}')]
                    last_segment = new
                    for d in new:
                        if not (d.amount > 0 and math.isfinite(d.amount)):
                            raise ParseError(self._not_positive(d))
                        drafts.append(d)
                        produced.append(d)
                        through = (_says_through(seg) or inherited) and d.action != 'stop'
                        if steps and steps[-1]['action'] == d.action and \
                                steps[-1].get(_THROUGH, False) == through:
                            steps[-1]['amount'] += d.amount
                            counts[-1] += d.count
                        else:
                            steps.append({'action': d.action, 'amount': d.amount})
                            if through:
                                steps[-1][_THROUGH] = True
                            counts.append(d.count)
            if produced:
                # "go up, right, then the same again": a list said with commas is one run.
                last_clause = last_clause + produced if listed and last_clause else produced
        command = None
        if not steps and cancelled:
            command = 'cancel'
        elif (len(merged_clauses) == 1 and len(merged_clauses[0].segments) == 1
              and merged_clauses[0].segments[0].verb == 'stop'
              and not merged_clauses[0].segments[0].has_modifier):
            command = 'stop'
        for step in steps:
            step['amount'] = tidy_amount(step['amount'])
        return steps, drafts, command

    @staticmethod
    def _modifier_only(clause: Clause) -> bool:
        return all(not s.has_head and not s.cancel and not s.more
                   and not (s.ref and s.ref[0] in ('repeat', 'repeat_all', 'same'))
                   for s in clause.segments)

    def _gather(self, clauses: List[Clause], respective: bool) -> List[Clause]:
        """
        Join to a clause that distributes amounts ("each", "alternately", "respectively") the
        clauses before it that it is about: a list said with commas ("go left, up and right
        twice each"), or any bare moves when it has fewer than two of its own ("go up then
        right, alternately, 3 times").

        :param respective: the pass before modifier-only clauses are merged, for
            "respectively" only: the amounts said with commas ("2, 3 and 4 times
            respectively") are gathered in order too.
        """
        out: List[Clause] = []
        for clause in clauses:
            if respective and clause.respective:
                while out and clause.listed and (out[-1].bare or self._modifier_only(out[-1])):
                    self._join(out.pop(), clause)
            elif not respective and clause.distributes:
                while out and out[-1].bare and (
                        clause.listed or sum(s.has_head for s in clause.segments) < 2):
                    self._join(out.pop(), clause)
            out.append(clause)
        return out

    @staticmethod
    def _join(before: Clause, clause: Clause):
        """Put ``before``'s segments at the start of ``clause``."""
        clause.segments[:0] = before.segments
        clause.opener = before.opener
        clause.each |= before.each
        clause.alternate |= before.alternate
        clause.respective |= before.respective

    def _continues(self, seg: Segment, new: List[Draft], drafts: List[Draft]) -> bool:
        """
        ``seg`` goes on with the drive before it, which had no distance said: "drive through
        the cloth, about 2 m more", "go through the curtain and keep going for 2 m".
        """
        if len(new) != 1 or not drafts or not seg.amounts or seg.counts or seg.ref:
            return False
        if not seg.more and not (seg.verb == 'advance' and not seg.dirs and not seg.action):
            return False
        said = drafts[-1]
        return said.default and said.action == new[0].action \
            and self.action_set[said.action].unit == 'm'

    @staticmethod
    def _attach(target: Segment, extra: Segment):
        if extra.amounts and target.amounts:
            raise ParseError(f'I found two amounts for {target.text!r}: '
                             f'{target.amounts[0].text!r} and {extra.amounts[0].text!r}.')
        if extra.counts and target.counts:
            raise ParseError(f'I found two counts for {target.text!r}.')
        target.amounts += extra.amounts
        target.counts += extra.counts
        target.small |= extra.small
        target.ref = target.ref or extra.ref
        target.dest = target.dest or extra.dest
        target.path = target.path or extra.path
        target.words += extra.words

    def _expand(self, clause: Clause) -> List[List[Segment]]:
        """
        The segments of a clause in execution order, with "each", "alternately" and
        "respectively" applied.
        """
        segs = clause.segments
        if clause.respective:
            segs = self._respectively(clause)
            if not clause.each:
                return [segs]
        if not (clause.each or clause.alternate) or len(segs) < 2:
            return [segs]
        extra = [s for s in segs if not s.has_head and (s.amounts or s.counts)]
        if extra:
            said = [a.text for s in segs for a in s.amounts] + [c[1] for s in segs
                                                                for c in s.counts]
            found = f'{_plural(len(said), "amount")} ({", ".join(said)})'
            if clause.alternate:
                raise ParseError(f'"alternately" takes one count, how many rounds, but I found '
                                 f'{found}; say one.')
            raise ParseError(f'"each" gives every move the same count, but I found {found}; '
                             'say one, or say "respectively" to pair them with the moves in '
                             'order.')
        last = segs[-1]
        if clause.alternate:
            rounds = 1
            if last.counts:
                rounds = last.counts.pop()[0]
            if not isinstance(rounds, int) or rounds < 1:
                raise ParseError(f'I cannot alternate {rounds!r} times.')
            if rounds * len(segs) > 4 * self.action_set.max_steps:
                raise ParseError(f'alternating {rounds} times makes {rounds * len(segs)} steps; '
                                 f'at most {self.action_set.max_steps} are allowed.')
            return [segs] * rounds
        for seg in segs[:-1]:
            if not seg.counts and last.counts:
                seg.counts = list(last.counts)
            if not seg.amounts and last.amounts:
                seg.amounts = list(last.amounts)
        return [segs]

    def _respectively(self, clause: Clause) -> List[Segment]:
        """
        The moves of a "respectively" clause, each with its amount: the amounts said pair
        with the moves in order ("go left and up 2 and 3 times respectively" is left 2, up
        3; so is "go left 2 and up 3 respectively"). A bare number takes the unit said after
        it ("2 and 3 times", "30 and 45 degrees"). Any other number of amounts is refused:
        which move gets which would be a guess.
        """
        moves = [s for s in clause.segments if s.has_head]
        if not moves:
            return clause.segments
        said: List[Tuple[str, object, Segment]] = []
        for seg in clause.segments:
            said += [('amount', a, seg) for a in seg.amounts]
            said += [('count', c, seg) for c in seg.counts]
            if not seg.has_head and (seg.ref or seg.small or seg.dest or seg.more or seg.cancel):
                raise ParseError(f'I cannot pair {seg.text!r} with a move; say each move with '
                                 'its amount.', hard=False)
        if clause.each and len(said) == 1:
            # "go left and up twice each respectively": one count for every move.
            for seg in moves:
                seg.amounts, seg.counts = [], []
            kind, value, _ = said[0]
            (moves[-1].amounts if kind == 'amount' else moves[-1].counts).append(value)
            return moves
        if clause.alternate or clause.each:
            raise ParseError('I cannot take "respectively" together with "each" or '
                             '"alternately"; say one of them.', hard=False)
        labels = [self._move_label(m) for m in moves]
        if len(said) != len(moves):
            amounts = ', '.join(v.text if k == 'amount' else v[1] for k, v, _ in said)
            pairs = [f'{label} {n}' for n, label in enumerate(labels[:3], 2)]
            example = pairs[0] if len(pairs) == 1 else ', '.join(pairs[:-1]) + ' and ' + pairs[-1]
            raise ParseError(
                f'"respectively" pairs each move with one amount, but I found '
                f'{_plural(len(moves), "move")} ({", ".join(labels)}) and '
                f'{_plural(len(said), "amount")} ({amounts or "none"}); say one amount '
                f'per move (for example {example!r}).')
        unit = None
        for k in reversed(range(len(said))):
            kind, value, seg = said[k]
            if kind == 'count':
                unit = 'times'
            elif value.dim is not None:
                unit = (value.dim, value.factor)
            elif unit == 'times':
                count = int(value.value) if float(value.value).is_integer() else value.value
                said[k] = ('count', (count, f'{value.text} times'), seg)
            elif unit is not None:
                said[k] = ('amount', Amount(value.value, unit[0], unit[1], value.text), seg)
        out = []
        for move, label, (kind, value, _) in zip(moves, labels, said):
            text = value.text if kind == 'amount' else value[1]
            out.append(dataclasses.replace(
                move, amounts=[value] if kind == 'amount' else [],
                counts=[value] if kind == 'count' else [], words=[label, text]))
        return out

    @staticmethod
    def _move_label(seg: Segment) -> str:
        """A move as said, without its amount: ``'left'``, ``'turn right'``."""
        if seg.action is not None:
            return seg.action.replace('_', ' ')
        words = [seg.verb_text] if seg.verb_text and seg.verb not in ('move', 'advance') \
            else []
        return ' '.join(words + [t for _, t in seg.dirs]) or seg.verb_text or 'go'

    def _repeat(self, seg: Segment, last_clause, drafts, previous) -> List[Draft]:
        times = 1
        if seg.counts:
            times = seg.counts[0][0]
        if not isinstance(times, int) or times < 1:
            raise ParseError(f'I cannot repeat something {times!r} times.')
        if seg.ref[0] == 'repeat_all':
            source = list(drafts)
        else:
            source = list(last_clause)
        if not source and previous:
            source = [Draft(s['action'], s['amount'] if s.get('amount') is not None
                            else self.action_set[s['action']].default_amount, 1.0,
                            'the previous instruction')
                      for s in previous if s.get('action') in self.action_set]
        if not source:
            raise ParseError(f'There is nothing before {seg.ref[3]!r} to repeat; say what to do.',
                             hard=False)
        if seg.ref[0] == 'repeat' and seg.ref[3] in MORE_OF_A_COUNT and len(source) == 1 \
                and source[0].times > 1:
            # "left three times and once more" is left four times, not six.
            d = source[0]
            return [dataclasses.replace(d, amount=d.amount / d.times * times,
                                        count=d.count / d.times * times, times=times,
                                        text=seg.text)]
        if times * len(source) > 4 * self.action_set.max_steps:
            raise ParseError(f'repeating that {times} times makes too many steps; at most '
                             f'{self.action_set.max_steps} are allowed.')
        return [dataclasses.replace(d, text=seg.text) for _ in range(times) for d in source]

    def _segment_steps(self, seg: Segment, history) -> List[Draft]:
        if seg.dest and not seg.amounts and not seg.small and not seg.ref:
            raise ParseError(
                f'I cannot tell how far {seg.dest!r} is; say how far '
                f'(for example {self.example()!r}).')
        plan = self._actions_for(seg)
        if len(seg.amounts) > 1:
            raise ParseError(f'I found more than one amount in {seg.text!r}; give one per move.',
                             hard=False)
        if len(seg.counts) > 1:
            raise ParseError(f'I found more than one count in {seg.text!r}.', hard=False)
        count = seg.counts[0][0] if seg.counts else 1
        ref_count = ref_amount = None
        if seg.ref is not None and seg.ref[0] in ('count', 'amount'):
            ref_count, ref_amount = self._lookup(seg, history, plan[-1][0])
        out = []
        for action_name, amount, fixed in plan:
            action = self.action_set[action_name]
            default = False
            if amount is not None:
                base = self._convert(action, amount)
            elif fixed is not None:
                base = fixed
            elif ref_amount is not None and action_name == plan[-1][0]:
                base = ref_amount
            elif seg.small:
                base = self.settings.small_amount(action.unit)
            else:
                base, default = action.default_amount, True
            times = count if action_name == plan[-1][0] or len(plan) == 1 else 1
            if ref_count is not None and action_name == plan[-1][0]:
                times = ref_count
            if action.unit == 'cells':
                step_count = base * times / (action.default_amount or 1.0)
            else:
                step_count = times
            out.append(Draft(action_name, base * times, step_count, seg.text, default, times))
        return out

    def _lookup(self, seg: Segment, history, own_action: str):
        """
        Resolve a back-reference: ``(count, None)`` or ``(None, amount)``.

        "As many times as you went up" counts every move up in this instruction; "as many
        times as before" and "the same distance" take the move just before.
        """
        steps, counts, previous = history
        kind, target_dir, target_verb, words = seg.ref
        # "as many times as the first move": the first; otherwise the latest.
        first = 'first' in words.split()
        target = None
        if target_dir is not None:
            probe = Segment(verb=target_verb, dirs=[(target_dir, target_dir)])
            try:
                target = self._actions_for(probe)[-1][0]
            except ParseError:
                raise ParseError(f'I cannot tell which move {words!r} refers to.') from None
        for pool in (list(zip(steps, counts)),
                     [(s, None) for s in previous if s.get('action') in self.action_set]):
            if target is not None:
                found = [(s, c) for s, c in pool if s['action'] == target]
            elif kind == 'amount':
                unit = self.action_set[own_action].unit
                found = [(s, c) for s, c in pool
                         if self.action_set[s['action']].unit == unit] or pool
            else:
                found = pool
            if not found:
                continue
            if first:
                found = found[:1]
            if kind == 'count':
                chosen = found if target is not None else found[-1:]
                total = sum(self._count_of(s, c) for s, c in chosen)
                return (int(round(total)) if abs(total - round(total)) < 1e-9 else total), None
            step = found[-1][0]
            source = self.action_set[step['action']]
            own = self.action_set[own_action]
            if source.unit != own.unit:
                raise ParseError(f'{words!r} refers to {step["action"].replace("_", " ")}, '
                                 f'measured in {UNIT_NAMES[source.unit]}, but '
                                 f'{own_action.replace("_", " ")} is measured in '
                                 f'{UNIT_NAMES[own.unit]}.')
            amount = step.get('amount')
            return None, source.default_amount if amount is None else amount
        what = 'earlier' if target is None else f'for {target.replace("_", " ")}'
        raise ParseError(f'{words!r}: there is no move {what} in this instruction to refer to.',
                         hard=False)

    def _count_of(self, step: dict, count: Optional[float]) -> float:
        action = self.action_set[step['action']]
        if action.unit == 'cells' or count is None:
            amount = step.get('amount')
            amount = action.default_amount if amount is None else amount
            return amount / (action.default_amount or 1.0) if action.unit == 'cells' else 1.0
        return count

    # The core of the grammar: which action(s) a segment means.
    def _actions_for(self, seg: Segment):
        """``[(action name, Amount or None, fixed amount or None), ...]`` for a segment."""
        if seg.action is not None:
            if seg.dirs:
                raise ParseError(f'I cannot combine {seg.action!r} with a direction in '
                                 f'{seg.text!r}.', hard=False)
            return [(seg.action, seg.amounts[0] if seg.amounts else None, None)]
        dirs = []
        for d, text in seg.dirs:
            if d not in [x for x, _ in dirs]:
                dirs.append((d, text))
        names = {d for d, _ in dirs}
        verb = seg.verb
        amount = seg.amounts[0] if seg.amounts else None
        if verb == 'stop':
            if dirs:
                raise ParseError(f'I cannot stop towards a direction ({seg.text!r}).',
                                 hard=False)
            return [(self._role('stop', seg.verb_text), amount, None)]
        if verb == 'reverse':
            if names - {'back'}:
                if self.grid and seg.verb_text == 'back up' and not names - {'back', 'up'}:
                    return [(self._role('up', 'up'), amount, None)]
                raise ParseError(f'I cannot {seg.verb_text} and go '
                                 f'{" ".join(t for _, t in dirs)} at once.', hard=False)
            if self.grid and seg.verb_text in ('back up', 'backup'):
                return [(self._role('up', 'up'), amount, None)]
            return [(self._role('backward', seg.verb_text), amount, None)]
        if 'back' in names and len(names) == 2 and self.grid:
            names.discard('back')
            dirs = [(d, t) for d, t in dirs if d != 'back']
        side = next((d for d in ('left', 'right') if d in names), None)
        if len(names & {'left', 'right'}) > 1 or len(names & {'up', 'down'}) > 1 \
                or len(names & {'forward', 'back'}) > 1:
            raise ParseError(f'{seg.text!r} names two opposite directions.', hard=False)
        turning = verb == 'turn' or 'around' in names or any(a.turn for a in seg.amounts)
        if not turning and amount is not None and amount.dim == 'angle' and side:
            turning = True
        if turning:
            if names - {'left', 'right', 'around'}:
                other = next(t for d, t in dirs if d not in ('left', 'right', 'around'))
                if verb == 'turn' and not self.grid:
                    raise ParseError(f'I can turn left or right, not {other!r}.')
                raise ParseError(self._unsupported(f'turn {other}'))
            if self.grid:
                raise ParseError(self._unsupported(seg.verb_text or 'turn'))
            if side is None:
                # Half a turn ends at the same heading either way round.
                if 'around' in names or any(a.turn for a in seg.amounts) or (
                        amount is not None and amount.dim in ('angle', None)
                        and amount.value * amount.factor == 180):
                    side = 'left'
                else:
                    raise ParseError(f'Which way should I turn for {seg.text!r}, '
                                     'left or right?', hard=False)
            fixed = 180.0 if 'around' in names and amount is None else None
            return [(self._role('turn_' + side, f'turn {side}'), amount, fixed)]
        if verb == 'veer':
            if side is None:
                raise ParseError(f'Which way should I {seg.verb_text}, left or right?',
                                 hard=False)
            return [(self._role('forward_' + side, f'{seg.verb_text} {side}'), amount, None)]
        if not names:
            # "Go through the curtain": a path with no direction is straight ahead.
            if verb == 'advance' or (seg.path and not self.grid) \
                    or (amount is not None and amount.dim in ('length', 'steps')
                        and not self.grid):
                return [(self._role('forward', 'go forward'), amount, None)]
            raise ParseError(
                f'Which way should I go for {seg.text!r}? Say for example '
                f'{self.example()!r}.', hard=False)
        if names == {'forward'}:
            return [(self._role('forward', f'{seg.verb_text or "go"} {dirs[0][1]}'), amount,
                     None)]
        if names == {'back'}:
            return [(self._role('backward', f'{seg.verb_text or "go"} {dirs[0][1]}'), amount,
                     None)]
        if names in ({'forward', 'left'}, {'forward', 'right'}):
            return [(self._role('forward_' + side, ' '.join(t for _, t in dirs)), amount,
                     None)]
        if len(names) > 1:
            raise ParseError(f'I cannot go {" and ".join(t for _, t in dirs)} at once; '
                             'say them one after the other.', hard=False)
        (d, text), = dirs
        if d in self.roles:
            return [(self.roles[d], amount, None)]
        if d in ('left', 'right') and 'turn_' + d in self.roles:
            # "go left" on a robot that turns: turn that way, then drive any distance given.
            role = self.roles['turn_' + d]
            if amount is None or amount.dim in ('angle', 'turns'):
                return [(role, amount, None)]
            if amount.dim is None and amount.value >= _BARE_ANGLE_MIN:
                # "left 90": no robot here drives 90 m in one step, so that is an angle.
                return [(role, Amount(amount.value, 'angle', 1.0, amount.text), None)]
            if amount.dim in ('length', 'steps', 'time') and 'forward' in self.roles:
                return [(role, None, None), (self.roles['forward'], amount, None)]
            raise ParseError(f'In {seg.text!r}, is {amount.text!r} metres or degrees? '
                             'Say the unit.')
        raise ParseError(self._unsupported(f'{seg.verb_text or "go"} {text}'))

    def _role(self, role: str, said: str) -> str:
        if role in self.roles:
            return self.roles[role]
        raise ParseError(self._unsupported(said))

    @staticmethod
    def _convert(action, amount: Amount) -> float:
        """An amount as said, in the action's unit; a unit that does not fit is an error."""
        unit, dim = action.unit, amount.dim
        value = amount.value * amount.factor
        if dim is None:
            return amount.value
        if dim == 'steps':
            return amount.value * action.default_amount
        if unit == 'm':
            if dim == 'length':
                return value
            if dim == 'time' and action.v:
                return value * abs(action.v)
        elif unit == 'deg':
            if dim in ('angle', 'turns'):
                return value
            if dim == 'time' and action.omega:
                return math.degrees(abs(action.omega)) * value
        elif unit == 's':
            if dim == 'time':
                return value
        elif unit == 'cells':
            if dim == 'cells':
                return value
        name = action.name.replace('_', ' ')
        raise ParseError(f'{name} is measured in {UNIT_NAMES.get(unit, unit)}, so '
                         f'{amount.text!r} ({_DIMENSION_NAMES.get(dim, dim)}) does not fit it.')

    # ---------------------------------------------------------------- messages

    def _unsupported(self, said: str) -> str:
        said = _SAID.get(said, said)
        return (f'I cannot {said}: the {self.action_set.name} actions are '
                f'{self.action_list()}.')

    def _not_positive(self, draft: Draft) -> str:
        unit = self.action_set[draft.action].unit
        return (f'{draft.action.replace("_", " ")} {_fmt(draft.amount)} '
                f'{_unit_word(draft.amount, unit)} (in {draft.text!r}): amounts must be '
                'more than zero.')

    def example(self) -> str:
        """A short instruction this action set understands, for messages."""
        for role, example in (('forward', 'go forward 2 m'), ('up', 'go up twice'),
                              ('turn_left', 'turn left 90 degrees')):
            if role in self.roles:
                return example
        action = self.action_set.actions[0]
        return f'{action.name.replace("_", " ")} {_fmt(action.default_amount)}'


def _roles(action_set: ActionSet) -> dict:
    """Map what a motion means (``forward``, ``turn_left``, ``up``...) to an action name."""
    roles = {}
    grid_moves = {(0, 1): 'up', (1, 0): 'right', (0, -1): 'down', (-1, 0): 'left'}
    for a in action_set.actions:
        role = None
        if a.unit == 'cells':
            role = grid_moves.get((a.dx, a.dy))
        elif a.unit == 'm':
            if a.v > 0:
                role = 'forward' if a.omega == 0 else (
                    'forward_left' if a.omega > 0 else 'forward_right')
            elif a.v < 0 and a.omega == 0:
                role = 'backward'
        elif a.unit == 'deg' and a.v == 0 and a.omega:
            role = 'turn_left' if a.omega > 0 else 'turn_right'
        elif a.unit == 's' and a.v == 0 and a.omega == 0:
            role = 'stop'
        if role is not None:
            roles.setdefault(role, a.name)
    return roles
