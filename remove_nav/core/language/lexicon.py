"""
The words the instruction parser knows, by what they do in an instruction.

Each entry maps a word, or a phrase (a tuple of words), to a token ``(kind, value)`` (a phrase
may also map to a tuple of tokens). Kinds:

- ``verb``: ``move``, ``advance`` (move, forward unless told otherwise), ``nudge`` (move a
  bit), ``turn``, ``veer`` (drive on an arc), ``reverse``, ``stop``;
- ``dir``: ``forward``, ``back``, ``left``, ``right``, ``up``, ``down``, compass points,
  ``around`` (half a turn);
- ``unit``: ``(dimension, factor)`` with dimensions ``length`` [m], ``angle`` [deg],
  ``time`` [s], ``cells``, ``steps`` (a number of default amounts), ``turns`` [full turns]
  and ``times`` (a repetition count);
- ``count``: once, twice, thrice; ``num``: numbers (number words are combined in the parser);
- ``angle``: a fixed turn such as a quarter turn, value [deg];
- ``small``: a bit, slightly (the settings say how much);
- ``seq`` (then, after that, punctuation) and ``and`` separate steps; ``each`` and
  ``alternate`` distribute a count over the steps of a clause, ``respective`` pairs the
  amounts of a clause with its moves in order ("left and up 2 and 3 times respectively");
- ``ref``: back-references, value ``count`` (the same number of times), ``amount`` (the same
  distance), ``repeat`` / ``repeat_all`` (do that again) or ``same`` (the same amount after a
  move, "then right the same"; the same again on its own, "then do the same");
- ``cancel``, ``neg`` (don't, not: refused, because dropping the word would invert it),
  ``unsupported`` (a motion no action set here has: fly, jump...), ``prep`` (value True for a
  destination such as "to the door", False for a path such as "through the curtain"),
  ``det``, ``more``, ``filler`` (words that carry no motion: please, now, the robot; also the
  hedges next to an amount, "about", "roughly", "or so", "give or take": they never change it).

The whole replies the language node answers before anything is parsed (:data:`YES_REPLY`,
:data:`NO_REPLY`, :data:`RESUME_REPLY`) are here too, at the end.
"""

import re

NUMBER_WORDS = {
    'zero': 0, 'one': 1, 'two': 2, 'three': 3, 'four': 4, 'five': 5, 'six': 6, 'seven': 7,
    'eight': 8, 'nine': 9, 'ten': 10, 'eleven': 11, 'twelve': 12, 'thirteen': 13,
    'fourteen': 14, 'fifteen': 15, 'sixteen': 16, 'seventeen': 17, 'eighteen': 18,
    'nineteen': 19,
}
TENS_WORDS = {
    'twenty': 20, 'thirty': 30, 'forty': 40, 'fourty': 40, 'fifty': 50, 'sixty': 60,
    'seventy': 70, 'eighty': 80, 'ninety': 90,
}

_UNITS = {
    'length': (('m', 'meter', 'meters', 'metre', 'metres', 'mtr', 'mtrs', 'mt'), 1.0),
    'length_cm': (('cm', 'cms', 'centimeter', 'centimeters', 'centimetre', 'centimetres'),
                  0.01),
    'length_mm': (('mm', 'millimeter', 'millimeters', 'millimetre', 'millimetres'), 0.001),
    'length_ft': (('ft', 'foot', 'feet'), 0.3048),
    'length_in': (('inch', 'inches'), 0.0254),
    'length_yd': (('yd', 'yds', 'yard', 'yards'), 0.9144),
    'length_km': (('km', 'kilometer', 'kilometers', 'kilometre', 'kilometres'), 1000.0),
    'angle': (('deg', 'degs', 'degree', 'degrees', 'degres', 'degreees'), 1.0),
    'angle_rad': (('rad', 'rads', 'radian', 'radians'), 57.29577951308232),
    'time': (('s', 'sec', 'secs', 'second', 'seconds'), 1.0),
    'time_min': (('min', 'mins', 'minute', 'minutes'), 60.0),
    'cells': (('cell', 'cells', 'square', 'squares', 'block', 'blocks', 'tile', 'tiles',
               'space', 'spaces', 'spot', 'spots'), 1.0),
    'steps': (('step', 'steps', 'stride', 'strides'), 1.0),
    'turns': (('turn', 'turns', 'rotation', 'rotations', 'revolution', 'revolutions'), 360.0),
    'times': (('time', 'times', 'x'), 1.0),
}

WORDS = {}
for _dim, (_words, _factor) in _UNITS.items():
    for _w in _words:
        WORDS[_w] = ('unit', (_dim.split('_')[0], _factor))

WORDS.update({w: ('verb', 'move') for w in (
    'go', 'move', 'head', 'drive', 'walk', 'travel', 'roll', 'come', 'ride', 'shift', 'scoot',
    'goo', 'mvoe', 'moev')})
WORDS.update({w: ('verb', 'nudge') for w in ('nudge', 'creep', 'edge')})
WORDS.update({w: ('verb', 'advance') for w in ('advance', 'proceed', 'continue', 'carry')})
WORDS.update({w: ('verb', 'turn') for w in (
    'turn', 'rotate', 'spin', 'pivot', 'swing', 'face', 'tunr', 'trun')})
WORDS.update({w: ('verb', 'veer') for w in (
    'veer', 'bear', 'curve', 'arc', 'swerve', 'drift', 'angle')})
WORDS.update({w: ('verb', 'reverse') for w in ('reverse', 'retreat', 'backup', 'reverse')})
WORDS.update({w: ('verb', 'stop') for w in (
    'stop', 'halt', 'wait', 'pause', 'freeze', 'hold', 'stay', 'stp', 'stopp')})
WORDS.update({w: ('dir', 'forward') for w in (
    'forward', 'forwards', 'fwd', 'ahead', 'straight', 'onward', 'onwards', 'foward',
    'forwad', 'frward', 'fowards', 'foreward', 'forword', 'forth')})
WORDS.update({w: ('dir', 'back') for w in (
    'back', 'backward', 'backwards', 'backword', 'backwords', 'rearward', 'rearwards',
    'bakc', 'bck')})
WORDS.update({w: ('dir', 'left') for w in (
    'left', 'leftward', 'leftwards', 'lft', 'lef', 'counterclockwise', 'anticlockwise',
    'counterclock')})
WORDS.update({w: ('dir', 'right') for w in (
    'right', 'rightward', 'rightwards', 'rigt', 'rite', 'rght', 'rihgt', 'rigth', 'clockwise')})
WORDS.update({w: ('dir', 'up') for w in ('up', 'upward', 'upwards')})
WORDS.update({w: ('dir', 'down') for w in ('down', 'downward', 'downwards', 'dwn')})
WORDS.update({
    'north': ('dir', 'up'), 'northward': ('dir', 'up'), 'northwards': ('dir', 'up'),
    'south': ('dir', 'down'), 'southward': ('dir', 'down'), 'southwards': ('dir', 'down'),
    'east': ('dir', 'right'), 'eastward': ('dir', 'right'), 'eastwards': ('dir', 'right'),
    'west': ('dir', 'left'), 'westward': ('dir', 'left'), 'westwards': ('dir', 'left'),
})
WORDS.update({
    'once': ('count', 1), 'twice': ('count', 2), 'thrice': ('count', 3),
    'half': ('num', 0.5), 'slightly': ('small', True), 'somewhat': ('small', True),
    'bit': ('small', True),
    'then': ('seq', None), 'next': ('seq', None), 'after': ('seq', None),
    'afterwards': ('seq', None), 'afterward': ('seq', None), 'finally': ('seq', None),
    'lastly': ('seq', None), 'thn': ('seq', None), 'than': ('seq', None),
    'and': ('and', None), 'plus': ('and', None), 'n': ('and', None), '&': ('and', None),
    'each': ('each', None), 'apiece': ('each', None),
    'alternately': ('alternate', None), 'alternating': ('alternate', None),
    'alternate': ('alternate', None), 'alternatingly': ('alternate', None),
    'respectively': ('respective', None),
    'again': ('ref', 'repeat'), 'repeat': ('ref', 'repeat'), 'same': ('ref', 'same'),
    'cancel': ('cancel', None), 'abort': ('cancel', None), 'nevermind': ('cancel', None),
    'not': ('neg', None), 'dont': ('neg', None), 'never': ('neg', None), 'no': ('neg', None),
    'nope': ('neg', None), 'without': ('neg', None), 'doesnt': ('neg', None),
    'cant': ('neg', None), 'shouldnt': ('neg', None), 'avoid': ('neg', None),
    'more': ('more', None), 'another': ('more', None), 'additional': ('more', None),
    'extra': ('more', None), 'further': ('more', None),
})
for _w in ('the', 'a', 'an', 'that', 'this', 'those', 'these', 'my', 'your', 'its', 'our',
           'their', 'his', 'her', 'some', 'yon'):
    WORDS[_w] = ('det', None)
for _w, _dest in (('to', True), ('into', True), ('onto', True), ('until', True),
                  ('till', True), ('til', True), ('unto', True), ('reach', True),
                  ('through', False), ('thru', False), ('past', False), ('under', False),
                  ('underneath', False), ('beneath', False), ('over', False),
                  ('along', False), ('across', False), ('between', False),
                  ('beside', False), ('alongside', False), ('by', False), ('near', False),
                  ('via', False), ('toward', False), ('towards', False), ('of', False),
                  ('around', False), ('round', False), ('at', False), ('in', False),
                  ('on', False), ('from', False), ('with', False), ('behind', True),
                  ('beyond', False), ('out', False)):
    WORDS[_w] = ('prep', _dest)
WORDS.update({w: ('unsupported', w) for w in (
    'fly', 'flying', 'flies', 'jump', 'jumps', 'jumping', 'hop', 'leap', 'climb', 'swim',
    'dive', 'dance', 'crawl', 'slide', 'strafe', 'sideways', 'sidestep', 'diagonal',
    'diagonally', 'levitate', 'teleport', 'hover', 'float', 'ascend', 'descend', 'lift',
    'raise', 'lower', 'grab', 'pick', 'drop', 'push', 'pull', 'kick', 'throw', 'shoot', 'open',
    'close', 'press', 'sit', 'kneel', 'crouch', 'duck', 'sing', 'beep', 'honk', 'charge',
    'dock', 'explore', 'follow', 'chase', 'patrol', 'search', 'find', 'navigate', 'upstairs',
    'downstairs', 'stairs', 'elevator', 'circle', 'circles', 'loop', 'zigzag', 'wiggle',
    'shake', 'nod', 'wave', 'attack', 'ram', 'crash', 'hit', 'smash', 'destroy', 'bump',
    'park', 'flip', 'somersault', 'tip', 'lean', 'tilt', 'sprint', 'jog', 'skip')})
for _w in (
        'please', 'pls', 'plz', 'plase', 'pleae', 'kindly', 'now', 'just', 'okay', 'ok', 'k',
        'okey', 'alright', 'allright', 'hey', 'hi', 'hello', 'so', 'um', 'umm', 'uh', 'er',
        'erm', 'hmm', 'well', 'can', 'could', 'would', 'will', 'you', 'u', 'i', 'we', 'want',
        'need', 'like', 'lets', 'let', 'us', 'me', 'robot', 'husky', 'buddy', 'mate', 'bot',
        'try', 'should', 'must', 'may', 'might', 'also', 'too', 'first', 'firstly', 'about',
        'roughly', 'approximately', 'approx', 'exactly', 'precisely', 'maybe', 'perhaps',
        'there', 'here', 'way', 'direction', 'side', 'hand', 'distance', 'total', 'it', 'is',
        'be', 'are', 'do', 'take', 'make', 'keep', 'get', 'carefully', 'safely', 'instead',
        'thanks', 'thank', 'cheers', 'yeah', 'yep', 'sure', 'for', 'little', 'tad', 'touch',
        'smidge', 'bit', 'ive', 'id', 'youre', 'ill', 'youll', 'again', 'am', 'being',
        'immediately', 'yourself', 'please', 'hand', 'sides', 'some', 'good', 'great',
        'fine', 'cool', 'as', 'going', 'moving', 'driving', 'turning', 'heading', 'once',
        '~', 'then', 'actually', 'okay', 'alright', 'ahh', 'oh', 'oops', 'sorry', 'yes',
        'correction', 'rather', 'ish', 'circa', 'approximate'):
    WORDS.setdefault(_w, ('filler', None))

PHRASES = {
    ('back', 'up'): ('verb', 'reverse'),
    ('push', 'on'): ('verb', 'advance'),
    ('hang', 'a'): ('verb', 'turn'),
    ('hook', 'a'): ('verb', 'turn'),
    ('push', 'through'): (('verb', 'advance'), ('prep', False)),
    ('press', 'on'): ('verb', 'advance'),
    ('back', 'off'): ('verb', 'reverse'),
    ('back', 'away'): ('verb', 'reverse'),
    ('in', 'reverse'): ('dir', 'back'),
    ('turn', 'around'): ('dir', 'around'),
    ('turn', 'round'): ('dir', 'around'),
    ('spin', 'around'): ('dir', 'around'),
    ('about', 'face'): ('angle', 180.0),
    ('about', 'turn'): ('angle', 180.0),
    ('u', 'turn'): ('angle', 180.0),
    ('uturn',): ('angle', 180.0),
    ('quarter', 'turn'): ('angle', 90.0),
    ('a', 'quarter', 'turn'): ('angle', 90.0),
    ('quarter', 'of', 'a', 'turn'): ('angle', 90.0),
    ('a', 'quarter', 'of', 'a', 'turn'): ('angle', 90.0),
    ('half', 'turn'): ('angle', 180.0),
    ('a', 'half', 'turn'): ('angle', 180.0),
    ('half', 'a', 'turn'): ('angle', 180.0),
    ('half', 'circle'): ('angle', 180.0),
    ('half', 'a', 'circle'): ('angle', 180.0),
    ('full', 'turn'): ('angle', 360.0),
    ('a', 'full', 'turn'): ('angle', 360.0),
    ('full', 'circle'): ('angle', 360.0),
    ('a', 'full', 'circle'): ('angle', 360.0),
    ('full', 'rotation'): ('angle', 360.0),
    ('a', 'full', 'rotation'): ('angle', 360.0),
    ('complete', 'turn'): ('angle', 360.0),
    ('right', 'angle'): ('angle', 90.0),
    ('a', 'right', 'angle'): ('angle', 90.0),
    ('a', 'bit'): ('small', True),
    ('a', 'little'): ('small', True),
    ('a', 'little', 'bit'): ('small', True),
    ('just', 'a', 'bit'): ('small', True),
    ('a', 'tad'): ('small', True),
    ('a', 'touch'): ('small', True),
    ('a', 'smidge'): ('small', True),
    ('a', 'moment'): ('small', True),
    ('a', 'sec'): (('num', 1.0), ('unit', ('time', 1.0))),
    ('a', 'second'): (('num', 1.0), ('unit', ('time', 1.0))),
    ('a', 'couple'): ('num', 2.0),
    ('a', 'couple', 'of'): ('num', 2.0),
    ('couple', 'of'): ('num', 2.0),
    ('a', 'pair', 'of'): ('num', 2.0),
    ('after', 'that'): ('seq', None),
    ('after', 'this'): ('seq', None),
    ('and', 'then'): ('seq', None),
    ('then', 'after', 'that'): ('seq', None),
    ('and', 'after', 'that'): ('seq', None),
    ('and', 'finally'): ('seq', None),
    ('and', 'lastly'): ('seq', None),
    ('followed', 'by'): ('seq', None),
    ('after', 'which'): ('seq', None),
    ('once', 'done'): ('seq', None),
    ('when', 'done'): ('seq', None),
    ('once', 'thats', 'done'): ('seq', None),
    ('when', 'youre', 'done'): ('seq', None),
    ('once', 'youve', 'done', 'that'): ('seq', None),
    ('after', 'doing', 'that'): ('seq', None),
    ('as', 'well', 'as'): ('and', None),
    ('each', 'time'): ('each', None),
    ('for', 'each'): ('each', None),
    ('in', 'turn'): ('alternate', None),
    ('in', 'turns'): ('alternate', None),
    ('by', 'turns'): ('alternate', None),
    ('taking', 'turns'): ('alternate', None),
    ('take', 'turns'): ('alternate', None),
    ('turn', 'and', 'turn', 'about'): ('alternate', None),
    ('in', 'alternation'): ('alternate', None),
    ('one', 'after', 'the', 'other'): ('alternate', None),
    ('one', 'after', 'another'): ('alternate', None),
    ('same', 'number', 'of', 'times'): ('ref', 'count'),
    ('same', 'amount', 'of', 'times'): ('ref', 'count'),
    ('same', 'number', 'of', 'steps'): ('ref', 'count'),
    ('same', 'number', 'of', 'cells'): ('ref', 'count'),
    ('same', 'number', 'of', 'squares'): ('ref', 'count'),
    ('same', 'number'): ('ref', 'count'),
    ('same', 'count'): ('ref', 'count'),
    ('equal', 'number', 'of', 'times'): ('ref', 'count'),
    ('as', 'many'): ('ref', 'count'),
    ('as', 'many', 'times'): ('ref', 'count'),
    ('as', 'many', 'steps'): ('ref', 'count'),
    ('as', 'many', 'cells'): ('ref', 'count'),
    ('as', 'many', 'squares'): ('ref', 'count'),
    ('as', 'often'): ('ref', 'count'),
    ('same', 'amount'): ('ref', 'amount'),
    ('same', 'distance'): ('ref', 'amount'),
    ('same', 'angle'): ('ref', 'amount'),
    ('same', 'time'): ('ref', 'amount'),
    ('as', 'far'): ('ref', 'amount'),
    ('as', 'far', 'as', 'before'): ('ref', 'amount'),
    ('as', 'far', 'as', 'previously'): ('ref', 'amount'),
    ('as', 'far', 'as', 'earlier'): ('ref', 'amount'),
    ('as', 'far', 'as', 'last', 'time'): ('ref', 'amount'),
    ('as', 'far', 'as', 'you', 'did'): ('ref', 'amount'),
    ('as', 'far', 'as', 'you', 'went'): ('ref', 'amount'),
    ('as', 'far', 'as', 'you', 'just', 'did'): ('ref', 'amount'),
    ('as', 'far', 'as', 'you', 'turned'): ('ref', 'amount'),
    ('as', 'far', 'as', 'the', 'last', 'one'): ('ref', 'amount'),
    ('as', 'much', 'as', 'before'): ('ref', 'amount'),
    ('as', 'much'): ('ref', 'amount'),
    ('as', 'long'): ('ref', 'amount'),
    ('do', 'that', 'again'): ('ref', 'repeat'),
    ('do', 'it', 'again'): ('ref', 'repeat'),
    ('do', 'this', 'again'): ('ref', 'repeat'),
    ('do', 'the', 'same'): ('ref', 'same'),
    ('do', 'the', 'same', 'thing'): ('ref', 'same'),
    ('the', 'same', 'again'): ('ref', 'same'),
    ('same', 'again'): ('ref', 'same'),
    ('repeat', 'that'): ('ref', 'repeat'),
    ('repeat', 'it'): ('ref', 'repeat'),
    ('repeat', 'this'): ('ref', 'repeat'),
    ('repeat', 'the', 'last', 'step'): ('ref', 'repeat'),
    ('repeat', 'the', 'last', 'move'): ('ref', 'repeat'),
    ('one', 'more', 'time'): ('ref', 'repeat'),
    ('once', 'more'): ('ref', 'repeat'),
    ('once', 'again'): ('ref', 'repeat'),
    ('repeat', 'everything'): ('ref', 'repeat_all'),
    ('repeat', 'all', 'of', 'that'): ('ref', 'repeat_all'),
    ('repeat', 'all', 'that'): ('ref', 'repeat_all'),
    ('repeat', 'the', 'whole', 'thing'): ('ref', 'repeat_all'),
    ('do', 'it', 'all', 'again'): ('ref', 'repeat_all'),
    ('do', 'all', 'of', 'that', 'again'): ('ref', 'repeat_all'),
    ('do', 'all', 'that', 'again'): ('ref', 'repeat_all'),
    ('do', 'everything', 'again'): ('ref', 'repeat_all'),
    ('all', 'over', 'again'): ('ref', 'repeat_all'),
    ('never', 'mind'): ('cancel', None),
    ('forget', 'it'): ('cancel', None),
    ('forget', 'that'): ('cancel', None),
    ('forget', 'about', 'it'): ('cancel', None),
    ('forget', 'about', 'that'): ('cancel', None),
    ('scratch', 'that'): ('cancel', None),
    ('belay', 'that'): ('cancel', None),
    ('disregard', 'that'): ('cancel', None),
    ('cancel', 'that'): ('cancel', None),
    ('call', 'it', 'off'): ('cancel', None),
    ('dont', 'move'): ('verb', 'stop'),
    ('do', 'not', 'move'): ('verb', 'stop'),
    ('stand', 'still'): ('verb', 'stop'),
    ('hold', 'still'): ('verb', 'stop'),
    ('hold', 'on'): ('verb', 'stop'),
    ('hold', 'position'): ('verb', 'stop'),
    ('hold', 'your', 'position'): ('verb', 'stop'),
    ('stay', 'put'): ('verb', 'stop'),
    ('stay', 'there'): ('verb', 'stop'),
    ('stay', 'still'): ('verb', 'stop'),
    ('sit', 'tight'): ('verb', 'stop'),
    ('stand', 'by'): ('verb', 'stop'),
    ('keep', 'going'): ('verb', 'advance'),
    ('keep', 'moving'): ('verb', 'advance'),
    ('keep', 'driving'): ('verb', 'advance'),
    ('keep', 'on'): ('verb', 'advance'),
    ('carry', 'on'): ('verb', 'advance'),
    ('go', 'on'): ('verb', 'advance'),
    ('move', 'on'): ('verb', 'advance'),
    ('drive', 'on'): ('verb', 'advance'),
    ('straight', 'on'): ('dir', 'forward'),
    ('straight', 'ahead'): ('dir', 'forward'),
    ('in', 'front'): ('dir', 'forward'),
    ('to', 'the', 'front'): ('dir', 'forward'),
    ('go', 'ahead', 'and'): ('filler', None),
    ('or', 'so'): ('filler', None),
    ('or', 'thereabouts'): ('filler', None),
    ('give', 'or', 'take'): ('filler', None),
    ('more', 'or', 'less'): ('filler', None),
    ('around', 'about'): ('filler', None),
    ('round', 'about'): ('filler', None),
    ('and', 'so', 'on'): ('filler', None),
    ('right', 'now'): ('filler', None),
    ('right', 'away'): ('filler', None),
    ('at', 'once'): ('filler', None),
    ('as', 'well'): ('filler', None),
    ('if', 'you', 'can'): ('filler', None),
    ('if', 'you', 'could'): ('filler', None),
    ('thank', 'you'): ('filler', None),
    ('make', 'sure', 'to'): ('filler', None),
    ('make', 'sure', 'you'): ('filler', None),
    ('from', 'there'): ('filler', None),
    ('from', 'here'): ('filler', None),
    ('up', 'to'): ('prep', True),
    ('as', 'far', 'as'): ('prep', True),
    ('all', 'the', 'way', 'to'): ('prep', True),
    ('in', 'front', 'of'): ('prep', True),
    ('next', 'to'): ('prep', True),
    ('away', 'from'): ('prep', True),
    ('out', 'of'): ('prep', False),
}

PHRASES_BY_FIRST = {}
for _phrase, _tok in sorted(PHRASES.items(), key=lambda item: -len(item[0])):
    PHRASES_BY_FIRST.setdefault(_phrase[0], []).append((_phrase, _tok))
MAX_PHRASE = max(len(p) for p in PHRASES)

# Words a spelling slip is corrected to (one edit away, two for long words; same first letter,
# four letters or more): motion and sequence words only, so a slip never turns into a filler or
# an unsafe word.
FUZZY_KINDS = ('verb', 'dir', 'count', 'unit', 'each', 'alternate', 'respective')
FUZZY_TARGETS = tuple(sorted({
    w for w, (kind, _) in WORDS.items()
    if kind in FUZZY_KINDS and len(w) >= 4}
    | {w for w in NUMBER_WORDS if len(w) >= 4} | set(TENS_WORDS)))

# Filler words that keep a reference phrase going: "as many times as you went up before".
REF_TAIL = frozenset((
    'as', 'that', 'you', 'went', 'go', 'did', 'moved', 'move', 'going', 'turned', 'turn',
    'rotated', 'drove', 'before', 'previously', 'earlier', 'the', 'last', 'time', 'when',
    'with', 'for', 'in', 'just', 'first', 'step', 'one', 'then', 'had', 'have', 'youve',
    'done', 'did', 'to', 'on', 'of', 'was', 'it', 'previous', 'like', 'headed', 'stepped',
    'said', 'told', 'asked', 'moves', 'i', 'we'))

# Whole replies, matched against all of the text ("yes, go left" is an instruction, not a yes).
YES_REPLY = re.compile(r'^\s*(yes|y|yeah|yep|ok|okay|confirm(ed)?|go ahead|do it|execute|'
                       r"correct|that'?s right|yes please)[\s.!]*$", re.IGNORECASE)
"""Confirms the plan awaiting the operator's yes (a language model's plan)."""
NO_REPLY = re.compile(r"^\s*(no|n|nope|wrong|discard|that'?s wrong)[\s.!]*$", re.IGNORECASE)
"""Discards the plan awaiting the operator's yes."""
RESUME_REPLY = re.compile(r'^\s*(resume|continue|carry on|go on|move on|you can go( now)?|'
                          r'drive on( yourself)?)[\s.!]*$', re.IGNORECASE)
"""Hands control back to the policy (after a stop); checked before "continue" is a drive."""
