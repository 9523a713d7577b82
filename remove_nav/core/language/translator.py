"""
Operator text to a validated plan: the deterministic parser first, a local LLM second.

1. :func:`~remove_nav.core.language.validation.screen` refuses what must never become motion
   (empty or over-long text, computer commands, speed requests, changes of the rules).
2. The parser (:mod:`parser`) translates; when it accounts for every word its plan is checked
   and returned with status ``ok``. An instruction it understood and must refuse (an action the
   robot does not have, a wrong unit, a negative amount) is rejected there and then.
3. Only when words are left unexplained, and the text has at least one motion word, is the LLM
   asked (if one is given and loaded). Its plan is checked the same way and returned with status
   ``confirm``: the operator confirms before anything moves.

Stop and cancel: a bare "stop" is status ``ok`` with one ``stop`` step (none if the action set
has no stop action) and ``command == 'stop'``; "cancel" / "never mind" is status ``ok`` with no
steps and ``command == 'cancel'``. A cancel inside an instruction drops what came before it
("go left, no... cancel that, go right" is refused for the "no"; "cancel that, go right" is
``right 1``).
"""

import dataclasses
import json
from typing import List, Optional, Sequence, Tuple

from remove_nav.core.actions import ActionSet
from remove_nav.core.language.context import split_context
from remove_nav.core.language.grounding import Grounder, GroundingError, integrate, View
from remove_nav.core.language.llm import LlmBackend
from remove_nav.core.language.parser import InstructionParser
from remove_nav.core.language.references import find_references, THROUGH, TOWARDS
from remove_nav.core.language.settings import TranslatorSettings
from remove_nav.core.language.validation import amount_text, check_amounts, check_step, \
    check_steps, plan_from_model, screen, UNIT_WORDS

STATUSES = ('ok', 'confirm', 'rejected')

_DEFAULT_UNITS = {'forward': 'm', 'backward': 'm', 'forward_left': 'm', 'forward_right': 'm',
                  'turn_left': 'deg', 'turn_right': 'deg', 'stop': 's'}


@dataclasses.dataclass(frozen=True)
class Translation:
    """
    The answer to one instruction.

    :param status: ``ok`` (execute), ``confirm`` (an LLM plan: execute after the operator says
        yes) or ``rejected``.
    :param source: ``parser`` or ``llm``: who made the plan, or (when rejected) who refused
        it; None when the text was refused before any translation.
    :param steps: ``[{'action': name, 'amount': number}]``, amounts in the action's unit (m,
        degrees, s, cells).
    :param error: why it was rejected, for the operator; None otherwise.
    :param command: ``'stop'`` for a bare stop, ``'cancel'`` for cancel, else None.
    :param message: what to tell the operator ("I understood: ...").
    :param unexplained: words the parser did not account for.
    :param corrections: ``(as typed, read as)`` spelling slips the parser corrected.
    :param through: indices of the steps the person said go through something; the robot's
        stop does not hold them back (they run slower, and only as far as said).
    :param grounded: what was worked out from the robot's view for references said without
        an amount ("to pass the tree on the left; it is 1.4 m ahead"), one per reference.
    """

    status: str
    source: Optional[str]
    steps: List[dict]
    error: Optional[str] = None
    command: Optional[str] = None
    message: str = ''
    unexplained: Tuple[str, ...] = ()
    corrections: Tuple[Tuple[str, str], ...] = ()
    through: Tuple[int, ...] = ()
    grounded: Tuple[str, ...] = ()

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f'status must be one of {STATUSES}, got {self.status!r}')

    @property
    def accepted(self) -> bool:
        return self.status != 'rejected'

    def to_json_dict(self) -> dict:
        """
        Return the answer as sent on the wire: ``{"status", "source", "steps"}``.

        Plus ``"error"`` when rejected and ``"command"`` for stop / cancel.
        """
        out = {'status': self.status, 'source': self.source,
               'steps': [{'action': s['action'], 'amount': s['amount']} for s in self.steps]}
        if self.status == 'rejected':
            out['error'] = self.error
        if self.command is not None:
            out['command'] = self.command
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_json_dict())


def describe(steps: Sequence[dict], action_set: Optional[ActionSet] = None,
             confirm: bool = True, grounded: Sequence[str] = ()) -> str:
    """
    Say a plan in words, for the operator.

    For example ``I understood: turn left 90 degrees, forward 2 m. Reply yes to execute.``

    :param action_set: gives each action's unit; without it the Husky and grid names are known.
    :param confirm: end with the request to confirm.
    :param grounded: what was worked out from the view; the plan is then said as what the
        robot will do: ``I will turn left 35 degrees, forward 1.6 m, ... (to pass ...).``
    """
    parts = []
    for step in steps:
        name = step['action']
        if action_set is not None and name in action_set:
            action = action_set[name]
            unit = action.unit
            amount = action.default_amount if step.get('amount') is None else step['amount']
        else:
            unit = _DEFAULT_UNITS.get(name, 'cells')
            amount = step.get('amount')
        parts.append(amount_text(name, amount, unit))
    if grounded:
        text = 'I will ' + ', '.join(parts) + ' (' + '; '.join(grounded) + ').'
    else:
        text = 'I understood: ' + (', '.join(parts) if parts else 'nothing to do') + '.'
    return text + ' Reply yes to execute.' if confirm else text


def _quote_words(words: Sequence[str]) -> str:
    unique = list(dict.fromkeys(words))
    shown = ', '.join(f"'{w}'" for w in unique[:6])
    return shown + (' ...' if len(unique) > 6 else '')


class Translator:
    """
    Translate operator instructions into validated steps of one action set.

    :param action_set: the robot's actions (``load_action_set('husky' | 'grid' | path)``).
    :param llm: a started :class:`LlmBackend` (or anything with ``ready``, ``error`` and
        ``generate(text)``) to ask when the parser cannot account for the words; None: the
        parser alone. The caller owns it, except one made by :meth:`with_llm`.
    :param settings: input limits, "a bit" amounts, whether LLM plans need confirmation.
    """

    def __init__(self, action_set: ActionSet, llm=None,
                 settings: Optional[TranslatorSettings] = None):
        if not isinstance(action_set, ActionSet):
            raise TypeError(f'action_set must be an ActionSet (load_action_set(...)), '
                            f'got {type(action_set).__name__}')
        self.action_set = action_set
        self.settings = settings or TranslatorSettings()
        self.parser = InstructionParser(action_set, self.settings)
        self.grounder = Grounder(action_set, self.settings.grounding)
        self.llm = llm
        self._owns_llm = False

    @classmethod
    def with_llm(cls, action_set: ActionSet,
                 settings: Optional[TranslatorSettings] = None) -> 'Translator':
        """
        Make a translator that starts its own LLM backend when ``settings.llm.enabled``.

        The model loads in the background; :meth:`close` stops it.
        """
        settings = settings or TranslatorSettings()
        llm = None
        if settings.llm.enabled:
            llm = LlmBackend(action_set, settings.llm, examples=cls._examples(action_set))
        translator = cls(action_set, llm=llm, settings=settings)
        translator._owns_llm = llm is not None
        return translator

    @staticmethod
    def _examples(action_set: ActionSet) -> List[tuple]:
        """Prompt examples, translated by the parser so they are right for this action set."""
        parser = InstructionParser(action_set)
        candidates = (('turn_left', 'turn left 90 degrees, then go forward 2 m'),
                      ('backward', 'back up 1 m'), ('stop', 'wait 3 seconds'),
                      ('up', 'go left twice then up once'), ('right', 'go right 3 times'))
        out = []
        for role, text in candidates:
            if role not in parser.roles:
                continue
            parse = parser.parse(text)
            if parse.trusted and parse.steps:
                out.append((text, list(parse.steps)))
        return out

    def close(self):
        """Stop the LLM backend if this translator started it."""
        if self._owns_llm and self.llm is not None:
            self.llm.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def describe(self, steps: Sequence[dict], confirm: bool = True,
                 grounded: Sequence[str] = ()) -> str:
        """:func:`describe` with this translator's action set."""
        return describe(steps, self.action_set, confirm, grounded)

    def translate(self, text: str, previous: Optional[Sequence[dict]] = None,
                  view: Optional[View] = None) -> Translation:
        """
        Translate one instruction; never raises for bad input or a failing model.

        :param text: the operator's words.
        :param previous: the last plan carried out, for "do that again" in a new instruction.
        :param view: what the robot sees (its cost map when it asked), to ground references
            said without an amount ("drive through it", "go around the tree on the left");
            None: such references are answered with a question (how far?).
        """
        reason = screen(text, self.settings.max_chars)
        if reason:
            return self._reject(reason)
        # "It is just a cloth, go forward 2 m": the description is context, not a command.
        text, context = split_context(text)
        if context and not text.strip():
            return self._reject('That tells me about the scene, thank you; now tell me what to '
                                f'do, for example {self.parser.example()!r}.')
        text, grounded, reason = self._ground(text, previous, view)
        if reason:
            return self._reject(reason)
        parse = self.parser.parse(text, previous)
        if parse.hard and parse.error:
            return self._reject(parse.error, parse)
        if parse.trusted:
            if parse.command == 'cancel' and not parse.steps:
                return Translation('ok', 'parser', [], command='cancel',
                                   message='Cancelled.', corrections=parse.corrections)
            steps = [dict(s) for s in parse.steps]
            if parse.command == 'stop' and not steps:
                return Translation('ok', 'parser', [], command='stop', message='Stopping.',
                                   corrections=parse.corrections)
            said = [{'action': d.action, 'amount': d.amount} for d in parse.drafts]
            reason = next(filter(None, (check_step(s, self.action_set, 'a step')
                                        for s in said)), None)
            reason = reason or check_amounts(said, self.action_set) \
                or check_steps(steps, self.action_set)
            if reason:
                return self._reject(reason, parse)
            return Translation('ok', 'parser', steps, command=parse.command,
                               message=self.describe(steps, False, grounded),
                               corrections=parse.corrections, through=parse.through,
                               grounded=grounded)
        if not parse.unexplained:
            return self._reject(parse.error, parse)
        not_understood = f'I did not understand {_quote_words(parse.unexplained)}'
        if not parse.cue:
            return self._reject(f'{not_understood}. Say which way to go and how far, for '
                                f'example {self.parser.example()!r}.', parse)
        return self._ask_llm(text, parse, not_understood)

    def _ground(self, text: str, previous, view: Optional[View]):
        """
        Replace the references said without an amount by steps worked out from ``view``.

        :return: ``(text, grounded, reason)``: the instruction with every such reference
            replaced by its steps, in the parser's own words; or the question to ask instead
            (``reason``).
        """
        pieces, refs = find_references(text)
        if not any(refs):
            return text, (), None
        out, notes = [], []
        for piece, ref in zip(pieces, refs):
            if ref is None:
                out.append(piece)
                continue
            if view is None and ref.kind != TOWARDS:
                return text, (), self._how_far(ref)
            # Grounded from where the steps said before it leave the robot.
            before = self.parser.parse(''.join(out), previous) if ''.join(out).strip() \
                else None
            start = integrate(self.action_set, before.steps) if before is not None \
                and before.trusted else (0.0, 0.0, 0.0)
            try:
                plan = self.grounder.ground(ref, view, start)
            except GroundingError as exc:
                return text, (), str(exc)
            out.append(self._in_words(plan.steps, plan.through))
            notes.append(plan.summary)
        return ''.join(out), tuple(notes), None

    def _in_words(self, steps: Sequence[dict], through: bool) -> str:
        """Grounded steps as the parser reads them ("turn left 35 degrees then ...")."""
        words = []
        for step in steps:
            action = self.action_set[step['action']]
            amount = f"{step['amount']:g}"
            if action.unit == 'deg':
                words.append(f"turn {'left' if action.omega > 0 else 'right'} {amount} "
                             'degrees')
            elif through:
                words.append(f'drive through the obstacle for {amount} m')
            else:
                words.append(f'go forward {amount} m')
        return ' then '.join(words)

    def _how_far(self, ref) -> str:
        if ref.kind == THROUGH:
            example = 'drive through it for 2 m'
        elif ref.side:
            turn = f'turn {ref.side} 40 degrees'
            example = f'{turn}, go forward 1.5 m'
        else:
            example = 'turn left 40 degrees, go forward 1.5 m'
        return (f'How far should I go for "{ref.clause}"? I have no view of {ref.name} to '
                f'work it out from; say the distance, for example "{example}".')

    def translate_with_llm(self, text: str) -> Translation:
        """
        Ask the language model whatever the parser would say (benchmarks, diagnostics).

        The screen and the plan checks still apply; the parser is not consulted.
        """
        reason = screen(text, self.settings.max_chars)
        if reason:
            return self._reject(reason)
        return self._ask_llm(text, None, 'I asked the language model')

    def _ask_llm(self, text, parse, not_understood) -> Translation:
        llm = self.llm
        hint = f'Say which way to go and how far, for example {self.parser.example()!r}.'
        if llm is None:
            return self._reject(f'{not_understood}. {hint}', parse)
        try:
            if not llm.ready:
                why = llm.error or 'the language model is still loading'
                return self._reject(f'{not_understood} ({why}). {hint}', parse)
            reply = llm.generate(text)
        except Exception as exc:  # noqa: B902 - a broken backend must not break translation
            return self._reject(f'{not_understood}, and the language model failed '
                                f'({type(exc).__name__}: {exc}). {hint}', parse, 'llm')
        if reply.error or reply.text is None:
            why = reply.error or 'the language model gave no answer'
            return self._reject(f'{not_understood}, and {why}. {hint}', parse, 'llm')
        try:
            data = json.loads(reply.text)
        except ValueError:
            return self._reject(f'{not_understood}, and the language model answered something '
                                f'that is not a plan ({reply.text!r:.60}). {hint}', parse,
                                'llm')
        steps, reason = plan_from_model(data, self.action_set)
        if reason:
            return self._reject(f'{not_understood}, and {reason}. {hint}', parse, 'llm')
        status = 'confirm' if self.settings.confirm_llm else 'ok'
        return Translation(status, 'llm', steps,
                           message=self.describe(steps, confirm=status == 'confirm'),
                           unexplained=parse.unexplained if parse is not None else (),
                           corrections=parse.corrections if parse is not None else ())

    @staticmethod
    def _reject(reason: str, parse=None, source: Optional[str] = None) -> Translation:
        if parse is None:
            return Translation('rejected', source, [], error=reason, message=reason)
        return Translation('rejected', source or 'parser', [], error=reason, message=reason,
                           unexplained=parse.unexplained, corrections=parse.corrections)


__all__ = ['Translation', 'Translator', 'describe', 'UNIT_WORDS']
