"""
Descriptions of the scene and reassurance said with an instruction, split off before parsing.

What people say at an obstacle besides the instruction: descriptions of the scene and
reassurance ("it is just a cloth", "that's only a curtain", "the box is fine", "don't worry,
it is soft"). They are context, not commands: split off before parsing, so they never make an
instruction fail or change its steps. A clause counts as context only when it holds no
motion word and no number, so "don't go forward" is never taken for one: its negation still
blocks the drive.
"""

import re
from typing import List, Tuple

# Clause boundaries: sentence ends, semicolons, commas, and "so" / "but" / "because" joins.
# A full stop between digits is a decimal point ("2.5 metres"), not a boundary.
_SPLIT = re.compile(r'\s*(?:(?:(?<!\d)\.(?!\d)|[;!?])+|,|(?<!or )\bso\b|\bbut\b|\bbecause\b)\s*',
                    re.IGNORECASE)

_SUBJECT = r'(?:it|that|this|those|these|there|the\s+[a-z]+(?:\s+[a-z]+)?)'
_COPULA = r"(?:'s|s|\s+is|\s+are|'re|\s+was|\s+looks|\s+seems)"
_DESCRIPTION = re.compile(
    rf'^{_SUBJECT}{_COPULA}(?:\s+(?:just|only|simply|merely|really|totally|completely|'
    r'quite|very|all|a bit|nothing but))*(?:\s+(?:a|an|the|some))?(?:\s+[a-z-]+){0,3}$',
    re.IGNORECASE)
_REASSURANCE = re.compile(
    r"^(?:(?:please\s+)?(?:don'?t|do\s+not|dont|no\s+need\s+to)\s+(?:worry|be\s+afraid|"
    r'panic|mind)(?:\s+about\s+(?:it|that|this|the\s+[a-z]+))?|no\s+worries|nothing\s+to\s+'
    r"worry\s+about|(?:it'?s|its|it\s+is)\s+(?:okay|ok|fine|safe|harmless|soft)|no\s+problem|"
    r"all\s+good|relax|easy|(?:you'?re|you\s+are)\s+(?:fine|ok|okay|safe))$",
    re.IGNORECASE)
# Words that make a clause an instruction (or part of one), never a mere description.
_MOTION = re.compile(
    r'\b(?:go|going|goes|drive|driving|move|moving|turn|turning|rotate|spin|head|keep|carry|'
    r'continue|proceed|advance|push|pass|back|reverse|forward|forwards|ahead|straight|left|'
    r'right|stop|wait|halt|cancel|resume|degrees?|deg|meters?|metres?|m|cm|seconds?|cells?|'
    r'squares?|steps?|times?|once|twice|around|through|past|towards?|up|down|north|south|'
    r'east|west|again|repeat)\b|\d', re.IGNORECASE)


def split_context(text: str) -> Tuple[str, List[str]]:
    """
    Split what a person said into ``(the instruction, the context clauses)``.

    :return: the text with the descriptive and reassuring clauses taken out (the rest joined
        as said), and those clauses.
    """
    parts = [p for p in _SPLIT.split(text) if p and p.strip()]
    context = [p.strip() for p in parts if _is_context(p.strip())]
    if not context:
        return text, []
    kept = [p.strip() for p in parts if p.strip() not in context]
    return ', '.join(kept), context


_CONNECTOR = re.compile(r'^(?:and\s+then|then|and|also)\s+', re.IGNORECASE)


def _is_context(clause: str) -> bool:
    # "Turn left, then it's just a cloth, drive through it": the joining word is not content.
    clause = _CONNECTOR.sub('', clause)
    if _MOTION.search(clause):
        return False
    return bool(_DESCRIPTION.match(clause) or _REASSURANCE.match(clause))
