"""
The parser's first stage: text to tokens of the lexicon, spelling slips corrected.

Numbers said in words are read as one number ("one hundred and eighty"), phrases of the
lexicon and the action set's own action names as one token each; a word the lexicon does not
know but that is one slip away from exactly one motion word is read as that word, and the
correction is reported (a slip is never read as a filler or an unsafe word).
"""

import re
from typing import List, Optional, Sequence, Tuple

from remove_nav.core.language import lexicon
from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.parse_types import Token

_TOKEN_RE = re.compile(
    r'(?P<num>(?<![\w.])-?\d+(?:\.\d+)?|\d+(?:\.\d+)?)(?P<unit>[a-z]+)?'
    r'|(?P<word>[a-z]+)|(?P<punct>[,;.!?:]+)|(?P<other>\S)')
_HYPHEN_RE = re.compile(r'(?<=[a-z])[-_/](?=[a-z])')
# "2ish", "2 m-ish", "2-ish metres": a hedge, read as the word "ish" (a filler).
_ISH_RE = re.compile(r'(?:(?<=\d)|-)ish\b')

# Words this long may have two slips ("alternetly", "alternativly"); shorter ones one.
_TWO_SLIPS_LENGTH = 9


def read_tokens(text: str, grammar: ActionGrammar) -> Tuple[List[Token], List[Tuple[str, str]]]:
    """
    Split ``text`` into tokens; return them with the ``(as typed, read as)`` corrections made.

    A "minus" or "negative" before a number makes it negative (and is refused later, as an
    amount that is not more than zero), rather than being left over as a word.
    """
    raw = _lex(text)
    words = [r[1] if r[0] == 'word' else None for r in raw]
    tokens: List[Token] = []
    negate = False
    i = 0
    while i < len(raw):
        kind, value, surface = raw[i]
        if kind == 'word' and value in ('minus', 'negative') and i + 1 < len(raw) \
                and (raw[i + 1][0] == 'num' or number_run(words, i + 1)[0] is not None):
            negate, i = True, i + 1
        elif kind == 'num':
            tokens.append(Token('num', -value if negate else value,
                                ('minus ' if negate else '') + surface))
            negate, i = False, i + 1
        elif kind == 'punct':
            tokens.append(Token('seq', None, surface))
            i += 1
        else:
            i, negate = _read_words(words, i, negate, tokens, grammar)
    return tokens, correct_slips(tokens)


def _lex(text: str) -> List[Tuple[str, object, str]]:
    """Cut the text into ``(kind, value, surface)``: numbers, words and punctuation."""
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
    return raw


def _read_words(words: Sequence[Optional[str]], i: int, negate: bool, tokens: List[Token],
                grammar: ActionGrammar) -> Tuple[int, bool]:
    """Read the phrase, number or word at ``words[i]``; return (next index, negate)."""
    match = _phrase_at(words, i, grammar)
    if match is not None:
        length, spec = match
        surface = ' '.join(words[i:i + length])
        specs = spec if isinstance(spec[0], tuple) else (spec,)
        for k, v in specs:
            tokens.append(Token(k, v, surface))
        return i + length, negate
    number, j = number_run(words, i)
    if number is not None:
        tokens.append(Token('num', -number if negate else number,
                            ('minus ' if negate else '') + ' '.join(words[i:j])))
        return j, False
    spec = lexicon.WORDS.get(words[i])
    if spec is not None:
        tokens.append(Token(spec[0], spec[1], words[i]))
    else:
        tokens.append(Token('unknown', None, words[i]))
    return i + 1, negate


def _phrase_at(words, i: int, grammar: ActionGrammar):
    """``(length, token spec)`` of the longest action name or lexicon phrase at ``i``, or None."""
    first = words[i]
    for phrase, name in grammar.action_phrases.get(first, ()):
        if tuple(words[i:i + len(phrase)]) == phrase:
            return len(phrase), ('action', name)
    for phrase, spec in lexicon.PHRASES_BY_FIRST.get(first, ()):
        if tuple(words[i:i + len(phrase)]) == phrase:
            return len(phrase), spec
    return None


def number_run(words: Sequence[Optional[str]], i: int) -> Tuple[Optional[float], int]:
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


# ---------------------------------------------------------------- spelling slips

def correct_slips(tokens: List[Token]) -> List[Tuple[str, str]]:
    """Replace unknown words that are slips of one lexicon word; return what was corrected."""
    corrections = []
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
    return corrections


def _correct(word: str, kinds: Sequence[str]) -> Optional[str]:
    """Return the one lexicon word ``word`` is a slip of, or None (ambiguous or no match)."""
    if len(word) < 4 or word in lexicon.REF_TAIL:
        return None
    matches = {}
    for t in lexicon.FUZZY_TARGETS:
        if t[0] == word[0] and _kind_of(t) in kinds:
            limit = 2 if min(len(word), len(t)) >= _TWO_SLIPS_LENGTH else 1
            distance = edits_apart(word, t, limit)
            if distance is not None:
                matches[t] = distance
    meanings = {lexicon.WORDS.get(t, ('num', t)) for t in matches}
    # Reported as the nearest word: "alternatly" reads as "alternately", not "alternate".
    return min(matches, key=lambda t: (matches[t], t)) if len(meanings) == 1 else None


def _kind_of(word: str) -> str:
    if word in lexicon.NUMBER_WORDS or word in lexicon.TENS_WORDS:
        return 'num'
    return lexicon.WORDS[word][0]


def edits_apart(a: str, b: str, limit: int) -> Optional[int]:
    """
    Count the edits from ``a`` to ``b`` when they are 1 to ``limit``; else return None.

    Edits are substitutions, insertions, deletions and swaps of neighbours (the optimal string
    alignment distance); the rows stop as soon as every cell is over the limit.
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
