"""
``remove-nav calibrate``: the uncertainty monitor's settings for a policy.

They come from held-out obstacle-free driving: the policy drives seeded obstacle-free episodes
(random goals up to 20 m in ``train``'s open ground by default; ``--scenarios`` takes turns
among several, such as ``train office``, so open ground and indoor sites are both in each
half). Half of the runs set the detector's baseline (the obstacle-free level
and noise of the epistemic stream) and its threshold (the lowest at which the false-request
rate's upper confidence bound meets the target); the other half count the false requests the
calibrated detector would have made.
"""

import argparse
import dataclasses
import sys

import numpy as np

from remove_nav.core.monitor import CALIBRATED


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='remove-nav calibrate',
        description='Calibrate the changepoint detector of uncertainty_monitor on obstacle-free '
                    'runs of a policy, and print the parameters for config/remove_nav.yaml.')
    parser.add_argument('--model', help='policy file (default: the shipped one)')
    parser.add_argument('--episodes', type=int, default=90, help='episodes (default 90)')
    parser.add_argument('--seed', type=int, default=5000, help='first seed (default 5000)')
    parser.add_argument('--scenarios', nargs='+', default=['train'], metavar='NAME',
                        help='obstacle-free scenarios to drive, in turn: episode i is in the '
                             '(i mod n)-th with seed SEED + i (default: train)')
    parser.add_argument('--target-rate', type=float, default=2e-4,
                        help='false requests per control step allowed (upper 90 %% bound; '
                             'default 2e-4: one per 250 s at 20 Hz)')
    parser.add_argument('--eps-min', type=float, default=CALIBRATED.eps_min,
                        help='absolute noise floor of the log transform [nats] (default '
                             f"{CALIBRATED.eps_min:g}, the shipped calibration's: with 0.05 "
                             "or 0.1 no threshold kept the shipped policy's runs quiet)")
    args = parser.parse_args(argv)
    from tqdm import tqdm
    from remove_nav.core.changepoint import ChangepointConfig
    from remove_nav.core.changepoint_calibration import baseline_from, calibrate, MIN_THRESHOLD
    from remove_nav.core.monitor import HelpDetector
    from remove_nav.core.policy import EnsemblePolicy
    from remove_nav.core.settings import ConfigError
    from remove_sim import HuskyWorld, load_scenario
    from remove_nav.runners.episode import drive_policy
    policy = EnsemblePolicy.load(args.model) if args.model else EnsemblePolicy.load_default()
    try:
        specs = [load_scenario(name) for name in args.scenarios]
    except ConfigError as exc:
        print(f'remove-nav calibrate: {exc}', file=sys.stderr)
        return 2
    episodes = []
    for i in tqdm(range(args.episodes), desc='driving', unit='ep'):
        with HuskyWorld(specs[i % len(specs)], seed=args.seed + i) as world:
            episodes.append(drive_policy(world, policy))
    # Fit on the first half, count on the second: with several scenarios each half holds
    # every one (in turn), and with an even count per turn the same share of each.
    half = len(episodes) // 2
    fit, held = episodes[:half], episodes[half:]
    try:
        config = baseline_from([e.epistemic for e in fit], ChangepointConfig(eps_min=args.eps_min))
        threshold = calibrate([e.epistemic for e in fit], target_rate=args.target_rate,
                              config=config).threshold
    except ConfigError as exc:
        print(f'remove-nav calibrate: {exc}', file=sys.stderr)
        return 2
    # The calibration gives the lowest safe threshold; MIN_THRESHOLD is kept when it is
    # higher, so unseen data has a margin.
    config = dataclasses.replace(config, threshold=max(threshold, MIN_THRESHOLD))
    false = sum(sum(HelpDetector(config).update(x).help for x in e.epistemic)
                for e in held)
    metres = sum(e.path_length for e in held)
    samples = sum(len(e.epistemic) for e in held)
    print(f'fit on {sum(len(e.epistemic) for e in fit)} samples ({half} episodes): baseline '
          f'{config.baseline:.4g} nats, scale {config.baseline_scale:.3g}, lowest safe threshold '
          f'{threshold:.4g} (using {config.threshold:.4g})')
    print(f'held out: {false} false requests in {samples} samples, {metres:.0f} m '
          f'({100 * false / max(metres, 1e-9):.2f} per 100 m)')
    print('uncertainty_monitor:\n  ros__parameters:\n    changepoint:')
    for key in ('baseline', 'baseline_scale', 'eps_min', 'threshold'):
        print(f'      {key}: {float(np.round(getattr(config, key), 6))}')
    return 0
