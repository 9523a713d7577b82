"""
``remove-nav translate``: one instruction -> the steps it becomes, as one JSON object.

With ``--scene NAME --seed S --pose X Y YAW`` the robot is placed at that pose in the seeded
scenario world (its odom frame), takes its LiDAR scan there and builds its cost map as the
``costmap_builder`` node would; references said without an amount ("drive through it", "go
around the tree on the left") are grounded in that view. Without a view they get a question.

Exit code 0 for ``ok`` and ``confirm`` (an LLM plan that would wait for the operator's yes),
1 for ``rejected``, 2 for a usage error (an unknown action set or scenario, a bad pose).
"""

import argparse
import math
import sys

from remove_nav.core.actions import load_action_set
from remove_nav.core.settings import ConfigError
from remove_nav.runners.scene import view_at


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='remove-nav translate',
        description='Translate an operator instruction into steps of an action set, the way '
                    'the language_feedback node does: deterministic parser first, the local '
                    'LLM only for words the parser cannot account for.',
        epilog='Example: remove-nav translate --actions grid "go left twice then up once"')
    parser.add_argument('text', help='the instruction, in quotes')
    parser.add_argument('--actions', default='husky',
                        help='action set: a shipped name (husky, grid) or a YAML path')
    parser.add_argument('--no-llm', action='store_true',
                        help='parser only: never start the language model')
    parser.add_argument('--model', metavar='GGUF', help='language model file (default: the '
                                                        'bundled SmolLM2-135M-Instruct)')
    view = parser.add_argument_group(
        "the robot's view", 'ground "through it", "around the tree on the left" in the cost map '
        'the robot builds at a pose of a seeded scenario world')
    view.add_argument('--scene', metavar='NAME', help='scenario name or YAML path')
    view.add_argument('--seed', type=int, default=0, help='scenario seed (default 0)')
    view.add_argument('--pose', type=float, nargs=3, metavar=('X', 'Y', 'YAW'),
                      help="robot pose in the world's odom frame [m, m, rad]")
    args = parser.parse_args(argv)
    if (args.scene is None) != (args.pose is None):
        parser.error('--scene and --pose go together')
    if args.pose is not None and not all(math.isfinite(v) for v in args.pose):
        parser.error(f'--pose must be three finite numbers, got {args.pose}')
    from remove_nav.core.language import LlmSettings, Translator, TranslatorSettings
    try:
        action_set = load_action_set(args.actions)
        seen = view_at(args.scene, args.seed, args.pose) if args.scene else None
    except ConfigError as exc:
        print(f'remove-nav translate: {exc}', file=sys.stderr)
        return 2
    translation = Translator(action_set).translate(args.text, view=seen)
    if translation.status == 'rejected' and translation.unexplained and not args.no_llm:
        # Only words the parser could not account for are worth the model's load time.
        settings = TranslatorSettings(llm=LlmSettings(model_path=args.model or ''))
        with Translator.with_llm(action_set, settings) as translator:
            if translator.llm is not None:
                translator.llm.wait_ready(settings.llm.load_timeout_s)
            translation = translator.translate(args.text, view=seen)
    print(translation.to_json())
    return 1 if translation.status == 'rejected' else 0
