"""
The parser's second stage: tokens combined into the phrases a clause is made of.

A number with its unit becomes an amount or a count ("2 m", "3 times", "x3"); a preposition
with the unknown nouns after it becomes a place ("through the curtain"), so the nouns are
accounted for. Each rule below takes the token at one position, or leaves it to the next rule;
a token no rule takes passes through as it is.
"""

from typing import Callable, List, Optional, Tuple

from remove_nav.core.language.action_grammar import ActionGrammar
from remove_nav.core.language.parse_types import Amount, THROUGH_WORDS, Token

# Hedges said between a number and its unit ("2-ish m", "2 or so metres"), passed over.
_NUMBER_HEDGES = ('ish', 'or so')
_PRONOUNS = ('it', 'that', 'this', 'them', 'there')

Rule = Callable[[List[Token], int, List[Token], ActionGrammar], Optional[int]]
"""``rule(tokens, n, out, grammar)``: append what ``tokens[n]`` makes to ``out`` and return
the index after what it took, or None (and append nothing) when the rule does not apply."""


def combine(tokens: List[Token], grammar: ActionGrammar) -> List[Token]:
    """Combine numbers with units into amounts or counts and places after prepositions."""
    out: List[Token] = []
    n = 0
    while n < len(tokens):
        for rule in RULES:
            taken = rule(tokens, n, out, grammar)
            if taken is not None:
                n = taken
                break
        else:
            out.append(tokens[n])
            n += 1
    return out


def _after(tokens: List[Token], n: int, k: int = 1) -> Optional[Token]:
    return tokens[n + k] if n + k < len(tokens) else None


def _either_amount(tokens, n, out, grammar) -> Optional[int]:
    """Read "a metre or two", "2 or 3 times", "once or twice" as a range (refused later)."""
    tok, nxt = tokens[n], _after(tokens, n)
    if not (tok.kind == 'unknown' and tok.text == 'or' and out
            and out[-1].kind in ('amount', 'count') and nxt is not None
            and nxt.kind in ('num', 'count')):
        return None
    said = out[-1].value.text if out[-1].kind == 'amount' else out[-1].text
    said = f'{said} or {nxt.text}'
    n += 2
    if n < len(tokens) and tokens[n].kind == 'unit':
        said += ' ' + tokens[n].text
        n += 1
    out.append(Token('range', None, said))
    return n


def _right_through(tokens, n, out, grammar) -> Optional[int]:
    """Read "drive right through the cloth" as straight through, not a turn."""
    tok, nxt = tokens[n], _after(tokens, n)
    if tok.kind == 'dir' and tok.text == 'right' and not grammar.grid and nxt is not None \
            and nxt.kind == 'prep' and nxt.text in THROUGH_WORDS \
            and not (out and out[-1].kind == 'verb' and out[-1].value in ('turn', 'veer')):
        out.append(Token('filler', None, tok.text))
        return n + 1
    return None


def _one_before_unit(tokens, n, out, grammar) -> Optional[int]:
    """Read the article of "a metre", "an inch" as the number one."""
    tok, nxt = tokens[n], _after(tokens, n)
    if tok.kind == 'det' and tok.text in ('a', 'an') and nxt is not None \
            and nxt.kind == 'unit' and nxt.value[0] != 'times':
        return _read_number(tokens, n, out, Token('num', 1.0, tok.text))
    return None


def _another_before_unit(tokens, n, out, grammar) -> Optional[int]:
    """Read "another metre" as one more metre."""
    tok, nxt = tokens[n], _after(tokens, n)
    if tok.kind == 'more' and tok.text == 'another' and nxt is not None \
            and nxt.kind == 'unit' and nxt.value[0] not in ('times', 'steps'):
        out.append(tok)
        return _read_number(tokens, n, out, Token('num', 1.0, tok.text))
    return None


def _number(tokens, n, out, grammar) -> Optional[int]:
    """Take a number, with the unit after it if any."""
    if tokens[n].kind != 'num':
        return None
    return _read_number(tokens, n, out, tokens[n])


def _read_number(tokens: List[Token], n: int, out: List[Token], tok: Token) -> int:
    """Append the amount or count the number ``tok`` at ``n`` starts; return the next index."""
    value, text, n = _number_lead(tokens, n, out, tok)
    nxt = _after(tokens, n)
    if nxt is not None and nxt.kind == 'unit':
        dim, factor = nxt.value
        if dim == 'times':
            out.append(Token('count', value, f'{text} {nxt.text}'))
        else:
            out.append(Token('amount', Amount(value, dim, factor, f'{text} {nxt.text}'), ''))
        return n + 2
    if out and out[-1].kind == 'unit' and out[-1].value[0] == 'times' and out[-1].text == 'x':
        out[-1] = Token('count', value, f'x{text}')
        return n + 1
    out.append(Token('amount', Amount(value, None, 1.0, text), ''))
    return n + 1


def _number_lead(tokens: List[Token], n: int, out: List[Token],
                 tok: Token) -> Tuple[float, str, int]:
    """
    Read what a number takes in before its unit; return (value, as said, index of its end).

    A hedge never changes the amount ("2-ish metres", "2 or so m"); "half a metre" keeps its
    article; "one and a half" adds the half; "2 more metres" is a "more" and 2 m.
    """
    value, text = tok.value, tok.text
    nxt = _after(tokens, n)
    while nxt is not None and nxt.kind == 'filler' and nxt.text in _NUMBER_HEDGES \
            and n + 2 < len(tokens) and tokens[n + 2].kind == 'unit':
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
        nxt = _after(tokens, n)
    if nxt is not None and nxt.kind == 'more':
        after = _after(tokens, n, 2)
        if after is not None and after.kind == 'unit':
            out.append(Token('more', None, nxt.text))
            text += ' ' + nxt.text
            n += 1
    return value, text, n


def _unit(tokens, n, out, grammar) -> Optional[int]:
    """Take a unit said without a number: "step" is a verb ("step left"), others are refused."""
    tok, nxt = tokens[n], _after(tokens, n)
    if tok.kind != 'unit':
        return None
    if tok.value[0] == 'steps':
        out.append(Token('verb', 'move', tok.text))
    elif tok.value[0] == 'times' and tok.text == 'x' and nxt is not None and nxt.kind == 'num':
        out.append(tok)
    else:
        out.append(Token('stray_unit', tok.value, tok.text))
    return n + 1


def _fixed_angle(tokens, n, out, grammar) -> Optional[int]:
    """Read "a quarter turn", "a u-turn" as an amount that is also the motion."""
    tok = tokens[n]
    if tok.kind != 'angle':
        return None
    out.append(Token('amount', Amount(tok.value, 'angle', 1.0, tok.text, turn=True), ''))
    return n + 1


def _place(tokens, n, out, grammar) -> Optional[int]:
    """Read "through the table cloth", "to the door" as a place, its nouns accounted for."""
    tok = tokens[n]
    if tok.kind != 'prep':
        return None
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
        out.append(Token('place', tok.value, ' '.join(t.text for t in tokens[n:m])))
        return m
    if tok.value is False and n + 1 < len(tokens) and tokens[n + 1].text in _PRONOUNS:
        # "Drive through it": a path through what is there, as "through the cloth".
        out.append(Token('place', False, f'{tok.text} {tokens[n + 1].text}'))
        return n + 2
    out.append(Token('filler', None, tok.text))
    return n + 1


RULES: Tuple[Rule, ...] = (_either_amount, _right_through, _one_before_unit,
                           _another_before_unit, _number, _unit, _fixed_angle, _place)
"""The rules in the order they are tried; the first that takes a token wins."""
