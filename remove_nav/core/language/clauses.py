"""
The parser's third stage: combined tokens to clauses, and clauses to segments.

Clauses end at sequencing words (then, after that, commas); a clause holds segments, split at
"and" or where a new motion starts ("go left 2 up 3"). A segment is one motion (a verb and/or
a direction) with its modifiers. Each kind of token has its own small handler below.
"""

from typing import Callable, Dict, List, Optional

from remove_nav.core.language import lexicon
from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.parse_types import Clause, ParseError, Segment, Token

_NEGATIONS = {'dont': "don't", 'doesnt': "doesn't", 'cant': "can't", 'shouldnt': "shouldn't"}


class _Reader:
    """The clauses read so far and the segment being read."""

    def __init__(self, tokens: List[Token], grammar: ActionGrammar):
        self.tokens = tokens
        self.grammar = grammar
        self.clauses = [Clause()]
        self.seg = Segment()
        self.opener: List[str] = []

    def close(self):
        """End the segment being read: keep it if it says anything, and start a new one."""
        seg, clauses = self.seg, self.clauses
        if seg.has_head or seg.has_modifier or seg.cancel or seg.dest or seg.more:
            clauses[-1].segments.append(seg)
        elif seg.path and not clauses[-1].segments and clauses[-1].listed \
                and len(clauses) > 1:
            # "drive forward 2 m, right through the cloth": the path of that drive.
            before = clauses[-2].segments[-1]
            before.path = before.path or seg.path
            before.words += seg.words
        self.seg = Segment()


def read_clauses(tokens: List[Token], grammar: ActionGrammar) -> List[Clause]:
    """Read combined tokens into clauses of segments; refuse what must not be guessed."""
    reader = _Reader(tokens, grammar)
    n = 0
    while n < len(tokens):
        handler = _HANDLERS.get(tokens[n].kind)
        taken = handler(reader, tokens[n], n) if handler is not None else None
        n = n + 1 if taken is None else taken
    reader.close()
    clauses = reader.clauses
    last = clauses[-1]
    if not last.segments and len(clauses) > 1:
        # "go up and right 3 times, alternately": the word after the list is about it.
        before = clauses[-2]
        before.each |= last.each
        before.alternate |= last.alternate
        before.respective |= last.respective
    return [c for c in clauses if c.segments]


Handler = Callable[[_Reader, Token, int], Optional[int]]
"""``handler(reader, token, n)``: read ``token`` (at index ``n``); return the next index, or
None for ``n + 1``."""


def _on_seq(r: _Reader, tok: Token, n: int):
    r.close()
    if r.clauses[-1].segments:
        r.opener = []
        r.clauses.append(Clause())
    r.opener.append(tok.text)
    r.clauses[-1].opener = ' '.join(r.opener)


def _on_and(r: _Reader, tok: Token, n: int):
    r.close()


def _on_negation(r: _Reader, tok: Token, n: int):
    said = _NEGATIONS.get(tok.text, tok.text)
    raise ParseError(f"I do not act on instructions that say what not to do ('{said}'); "
                     'tell me what to do instead.')


def _on_unsupported(r: _Reader, tok: Token, n: int):
    raise ParseError(r.grammar.unsupported(tok.text))


def _on_verb(r: _Reader, tok: Token, n: int):
    if r.seg.has_head and not _verb_fits(r.seg, tok):
        r.close()
    r.seg.verb, r.seg.verb_text = tok.value, tok.text
    r.seg.words.append(tok.text)


def _on_direction(r: _Reader, tok: Token, n: int):
    if r.seg.has_head and not _dir_fits(r.seg, tok):
        r.close()
    if tok.kind == 'dir':
        r.seg.dirs.append((tok.value, tok.text))
    else:
        r.seg.action = tok.value
    r.seg.words.append(tok.text)


def _on_amount(r: _Reader, tok: Token, n: int):
    amount, seg = tok.value, r.seg
    if amount.turn and seg.has_head and seg.amounts:
        r.close()
    elif not amount.turn and seg.has_head and (seg.amounts or seg.counts) \
            and _head_follows(r.tokens, n):
        r.close()
    r.seg.amounts.append(amount)
    r.seg.words.append(amount.text)


def _on_count(r: _Reader, tok: Token, n: int):
    if r.seg.has_head and r.seg.counts and _head_follows(r.tokens, n):
        r.close()
    r.seg.counts.append((int(tok.value) if float(tok.value).is_integer() else tok.value,
                         tok.text))
    r.seg.words.append(tok.text)


def _on_small(r: _Reader, tok: Token, n: int):
    r.seg.small = True
    r.seg.words.append(tok.text)


def _on_more(r: _Reader, tok: Token, n: int):
    r.seg.more = True


def _on_ref(r: _Reader, tok: Token, n: int) -> int:
    return _read_ref(r.tokens, n, r.seg)


def _on_each(r: _Reader, tok: Token, n: int):
    r.clauses[-1].each = True


def _on_alternate(r: _Reader, tok: Token, n: int):
    r.clauses[-1].alternate = True


def _on_respective(r: _Reader, tok: Token, n: int):
    r.clauses[-1].respective = True


def _on_range(r: _Reader, tok: Token, n: int):
    raise ParseError(f'{tok.text!r} gives two amounts; say one (for example '
                     f'{r.grammar.example()!r}).', hard=False)


def _on_cancel(r: _Reader, tok: Token, n: int):
    r.close()
    r.seg.cancel = True
    r.seg.words.append(tok.text)
    r.close()


def _on_place(r: _Reader, tok: Token, n: int):
    if tok.value:
        r.seg.dest = tok.text
    else:
        r.seg.path = tok.text
    r.seg.words.append(tok.text)


def _on_stray_unit(r: _Reader, tok: Token, n: int):
    raise ParseError(f'I found {tok.text!r} without a number; say how many '
                     f'(for example "2 {tok.text}").', hard=False)


_HANDLERS: Dict[str, Handler] = {
    'seq': _on_seq, 'and': _on_and, 'neg': _on_negation, 'unsupported': _on_unsupported,
    'verb': _on_verb, 'dir': _on_direction, 'action': _on_direction, 'amount': _on_amount,
    'count': _on_count, 'small': _on_small, 'more': _on_more, 'ref': _on_ref,
    'each': _on_each, 'alternate': _on_alternate, 'respective': _on_respective,
    'range': _on_range, 'cancel': _on_cancel, 'place': _on_place,
    'stray_unit': _on_stray_unit,
}
"""The handler of each token kind; the kinds not here (fillers, articles) only pass."""


def _head_follows(tokens: List[Token], n: int) -> bool:
    """Tell whether a motion word comes after ``tokens[n]`` before the clause or segment ends."""
    for tok in tokens[n + 1:]:
        if tok.kind in ('seq', 'and'):
            return False
        if tok.kind in ('dir', 'verb', 'action'):
            return True
    return False


def _verb_fits(seg: Segment, tok: Token) -> bool:
    """Tell whether the verb ``tok`` belongs to ``seg`` rather than starting a new segment."""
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


def _dir_fits(seg: Segment, tok: Token) -> bool:
    """Tell whether the direction ``tok`` belongs to ``seg`` rather than starting a new one."""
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


def _read_ref(tokens: List[Token], n: int, seg: Segment) -> int:
    """
    Read the back-reference at ``tokens[n]`` into ``seg``; return the index after it.

    "As many times as you went up" reads on to the move it names; the filler words it takes in
    are accounted for (their tokens become fillers).
    """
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
