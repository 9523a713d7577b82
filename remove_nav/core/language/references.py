"""
References to what the robot sees, said without an amount, picked out of an instruction.

"Drive through it", "go around the tree on the left", "pass it on the right", "go past the
crate", "keep it on your left", "keep going until you are past the table", "head towards the
door".

Such a clause names no distance, so the parser must not fill one in (its default would park
the robot inside a cloth). :func:`find_references` picks them out of an instruction; the
translator grounds them in the robot's view (:mod:`grounding`) or, without a view, asks how
far. A clause that says an amount ("drive through it for 2 m") or negates ("don't go around
it") is left to the parser: the amount is the person's, and a negation still blocks.
"""

import dataclasses
import re
from typing import List, Optional, Tuple

THROUGH, AROUND, BEYOND, TOWARDS = 'through', 'around', 'beyond', 'towards'
KINDS = (THROUGH, AROUND, BEYOND, TOWARDS)

# Clause boundaries of an instruction; the separators are kept to put the text back together.
_BOUNDARY = re.compile(r'(\s*(?:,|;|(?<!\d)\.(?!\d)|!|\?|\band then\b|\bthen\b|\bafter that\b|'
                       r'\band\b(?=\s+(?:then\s+)?(?:go|drive|turn|move|head|keep|pass|get|'
                       r'continue|carry|push|steer|back|reverse|rotate|stop|wait)\b))\s*)')
_SIDE_WORDS = r'(?:left|right)'
# "it", "the table cloth", "that big crate"; never a side ("the left") or a unit.
_OBJECT = (r'(?P<obj>it|that|this|them|there|(?:the|that|this|those|these|your)\s+'
           r'(?!left\b|right\b|side\b)[a-z]+(?:\s+(?!on\b|to\b|by\b|from\b|via\b|left\b|'
           r'right\b|and\b|then\b|until\b|till\b)[a-z]+)?)')
_ON_SIDE = (rf'(?:\s+(?:on|to|by|from|via|at)\s+(?:the|its|your|my)\s+(?P<side>{_SIDE_WORDS})'
            r'(?:\s+(?:hand\s+)?side)?|\s+(?P<side2>left|right)(?:wards?)?)')
_PATTERNS = (
    (THROUGH, re.compile(rf'\b(?:through|thru)(?:\s+{_OBJECT})?')),
    (AROUND, re.compile(rf'\b(?P<side3>{_SIDE_WORDS})\s+(?:around|round)\s+{_OBJECT}')),
    (AROUND, re.compile(rf'(?<!turn )(?<!spin )(?<!rotate )\b(?:around|round)\s+{_OBJECT}'
                        rf'(?:{_ON_SIDE})?')),
    (AROUND, re.compile(rf'\bkeep\s+{_OBJECT}\s+(?:on|to)\s+(?:your|the|my)\s+'
                        rf'(?P<keep>{_SIDE_WORDS})')),
    (BEYOND, re.compile(rf'\b(?:until|till|til|untill|till\s+you|until\s+you)\b.*?\b(?:past|'
                        rf'beyond|clear\s+of|behind)\s+{_OBJECT}')),
    (AROUND, re.compile(rf'\b(?:pass|passing|past|by|beside|overtake)\s+(?:by\s+)?{_OBJECT}'
                        rf'(?:{_ON_SIDE})?')),
    (TOWARDS, re.compile(rf'\b(?:towards?|up\s+to|over\s+to|to)\s+{_OBJECT}')),
)
_AMOUNT = re.compile(r'\d|\b(?:one|two|three|four|five|six|seven|eight|nine|ten|half|a\s+bit|'
                     r'a\s+little|a\s+metre|a\s+meter|a\s+few|once|twice|metres?|meters?|'
                     r'degrees?|seconds?)\b')
# A clause that gives only an amount belongs to the one before ("go through the curtain, about
# 3 meters"): it has no word of motion of its own.
_MOTION = re.compile(r'\b(?:go|drive|turn|move|head|keep|pass|get|continue|carry|push|steer|'
                     r'back|reverse|rotate|stop|wait|forward|ahead|straight|left|right)\b')
# A clause that carries on the drive before it ("..., about 2 m more", "and keep going for 2 m").
_MORE = re.compile(r'\b(?:more|another|further|keep\s+going|carry\s+on|on\s+for)\b')
_VERB = re.compile(r'\b(?:go|drive|move|head|keep|pass|get|continue|carry|push|steer|come|'
                   r'break|plough|plow)\b')
_NEGATION = re.compile(r"\b(?:don'?t|do\s+not|dont|never|not|no|avoid|without)\b")
# Nouns after "to" / "towards" that are not something in view: "turn to the left", "go to it".
_NOT_A_PLACE = re.compile(r'^(?:the|your|my)\s+(?:left|right)\b')


@dataclasses.dataclass(frozen=True)
class Reference:
    """
    One clause that refers to something the robot sees, with no amount said.

    :param kind: ``through``, ``around`` (past it on a side), ``beyond`` (straight on until
        past it) or ``towards`` (a place: a cost map cannot say where a door is).
    :param side: ``left`` / ``right`` for a detour, or None (the robot chooses).
    :param obj: what the person called it ("the table cloth", "it"), for the answer.
    :param clause: the clause as said.
    """

    kind: str
    side: Optional[str]
    obj: str
    clause: str

    @property
    def name(self) -> str:
        """Name the thing for an answer: "the cloth", or "it"."""
        return self.obj if self.obj.startswith(('the ', 'that ', 'this ')) else 'it'


def split_clauses(text: str) -> List[str]:
    """Split ``text`` into clauses and separators, in order (``''.join`` gives it back)."""
    return _BOUNDARY.split(text)


def _reference_in(clause: str) -> Optional[Reference]:
    said = clause.lower().replace('\u2019', "'")
    if not said.strip() or _AMOUNT.search(said) or _NEGATION.search(said):
        return None
    for kind, pattern in _PATTERNS:
        match = pattern.search(said)
        if match is None:
            continue
        groups = match.groupdict()
        obj = (groups.get('obj') or 'it').strip()
        if kind == TOWARDS and _NOT_A_PLACE.match(obj):
            return None
        side = groups.get('side') or groups.get('side2') or groups.get('side3')
        if groups.get('keep'):
            # "Keep it on your left": the robot goes by its right side.
            side = 'right' if groups['keep'] == 'left' else 'left'
        return Reference(kind, side, obj, clause.strip())
    return None


def find_references(text: str) -> Tuple[List[str], List[Optional[Reference]]]:
    """
    Find the clauses of an instruction, and for each the reference it makes (None: not one).

    :return: ``(pieces, references)`` of equal length: ``pieces`` alternate clause and
        separator as :func:`split_clauses` gives them; a separator's reference is None.
    """
    pieces = split_clauses(text)
    refs = [None if i % 2 else _reference_in(p) for i, p in enumerate(pieces)]
    for i in range(0, len(pieces), 2):
        if refs[i] is None:
            continue
        after = pieces[i + 2].lower() if i + 2 < len(pieces) else ''
        before = pieces[i - 2].lower() if i >= 2 else ''
        if _AMOUNT.search(after) and (not _MOTION.search(after) or _MORE.search(after)):
            refs[i] = None          # the amount that follows is the reference's own
        elif _AMOUNT.search(before) and not _VERB.search(pieces[i].lower()):
            refs[i] = None          # "drive forward 2 m, right through the cloth"
    return pieces, refs
