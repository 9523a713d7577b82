"""
The policy file format: one ``torch.save`` of plain values and tensors.

Only plain python values and tensors are stored, so a file loads with ``weights_only=True`` and
loading never runs code from it. This module packs, writes, reads and checks the dict (see
:data:`REQUIRED_KEYS`); :class:`~remove_nav.core.policy.EnsemblePolicy` turns it into a policy
and back.
"""

import os
import pathlib
import pickle
import re
from typing import Mapping, Union
import warnings

import numpy as np
from remove_nav.core import __version__
import torch

FORMAT = 'remove_nav/policy'
FORMAT_VERSION = 1
REQUIRED_KEYS = ('format', 'format_version', 'config', 'architecture', 'state_dict',
                 'featurizer', 'action_set', 'manifest')
"""Top-level keys of a policy file: a format marker and version, the
:class:`~remove_nav.core.policy.PolicyConfig` mapping, the network shape (members, input_dim,
hidden, output_dim), the stacked weights and input normalisation (a state dict), the PCA
featurizer state, the action set mapping, and the manifest (dataset, seeds, training metrics,
package version)."""

MANIFEST_KEYS = ('package_version', 'torch_version', 'seeds', 'training')
"""Manifest entries :func:`~remove_nav.core.training.train_policy` fills in; the caller adds
the rest (dataset, creation time, command line)."""


class CheckpointError(ValueError):
    """A file or dict that is not a usable policy file, with its source and the reason."""


def to_file_value(value, where):
    """Convert numpy arrays to tensors, numpy scalars to python, recursively; else TypeError."""
    if isinstance(value, np.ndarray):
        if value.dtype == object or value.dtype.kind in 'USV':
            raise TypeError(f'{where}: arrays of dtype {value.dtype} cannot be stored')
        return torch.from_numpy(np.ascontiguousarray(value).copy())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().clone()
    if isinstance(value, Mapping):
        return {k: to_file_value(v, f'{where}.{k}') for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(to_file_value(v, f'{where}[{i}]') for i, v in enumerate(value))
    # Subclasses (torch.__version__ is a str subclass) would be pickled by class and refused
    # by weights_only loading, so store the plain type.
    for plain in (bool, int, float, str):
        if isinstance(value, plain):
            return plain(value)
    if value is None:
        return None
    raise TypeError(f'{where}: {type(value).__name__} cannot be stored in a policy file; use '
                    f'plain python values and numpy arrays')


def from_file_value(value):
    """Invert :func:`to_file_value` for the featurizer state: tensors -> numpy."""
    if isinstance(value, torch.Tensor):
        return value.numpy()
    if isinstance(value, Mapping):
        return {k: from_file_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(from_file_value(v) for v in value)
    return value


def pack(config: Mapping, architecture: Mapping, state_dict: Mapping, featurizer: Mapping,
         action_set: Mapping, manifest: Mapping) -> dict:
    """
    Build the content of a policy file: plain python values and tensors (:data:`REQUIRED_KEYS`).

    :param config: the policy configuration as a mapping.
    :param architecture: plain ints and floats: members, input_dim, hidden, output_dim,
        prior_scale.
    :param state_dict: the network's tensors, copied onto the CPU.
    :param featurizer: the featurizer state (numpy arrays become tensors).
    :param action_set: the action set as a mapping.
    :param manifest: plain-value description of how the policy was made.
    :raises TypeError: naming a value that cannot be stored.
    """
    return {
        'format': FORMAT,
        'format_version': FORMAT_VERSION,
        'config': to_file_value(config, 'config'),
        'architecture': architecture,
        'state_dict': {k: v.detach().cpu().clone() for k, v in state_dict.items()},
        'featurizer': to_file_value(featurizer, 'featurizer'),
        'action_set': to_file_value(action_set, 'action_set'),
        'manifest': to_file_value(manifest, 'manifest'),
    }


def write(data: Mapping, path: Union[str, os.PathLike]) -> pathlib.Path:
    """
    Write a policy file's dict (via a temporary file, so a crash never leaves half of one).

    :return: the path written.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    torch.save(data, tmp)
    os.replace(tmp, path)
    return path


def read(path: Union[str, os.PathLike]):
    """
    Load the content of a file written by :func:`write` (``weights_only=True``, onto the CPU).

    :return: whatever the file holds; :func:`check_format` says whether it is a policy dict.
    :raises FileNotFoundError: when there is no file at ``path``.
    :raises CheckpointError: when torch cannot read it, saying why.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'no policy file at {path}')
    try:
        with warnings.catch_warnings():
            # A plain pickle (not a torch file) draws a protocol warning before the error
            # this raises anyway.
            warnings.filterwarnings('ignore', message='Detected pickle protocol')
            return torch.load(path, map_location='cpu', weights_only=True)
    except Exception as exc:  # torch raises many types for files it cannot read
        raise CheckpointError(f'not a remove_nav policy file: {path} '
                              f'({_load_failure(path, exc)})') from None


def check_format(data, source: str = '<checkpoint>'):
    """
    Check that ``data`` is a policy dict of a format version this package reads.

    :param source: the file it came from, for error messages.
    :raises CheckpointError: on a missing marker, a bad or newer version, or missing keys
        (named in the message).
    """
    if not isinstance(data, Mapping):
        raise CheckpointError(f'not a remove_nav policy file: {source} (it holds a '
                              f'{type(data).__name__}, not a policy dict)')
    if data.get('format') != FORMAT:
        keys = sorted(map(str, data))[:10]
        raise CheckpointError(f'not a remove_nav policy file: {source} (no '
                              f'"format": "{FORMAT}" marker; top-level keys {keys})')
    version = data.get('format_version')
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise CheckpointError(f'not a remove_nav policy file: {source} (bad format_version '
                              f'{version!r})')
    if version > FORMAT_VERSION:
        raise CheckpointError(f'{source}: policy file format version {version} is newer '
                              f'than this remove_nav {__version__} reads '
                              f'({FORMAT_VERSION}); upgrade remove_nav')
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise CheckpointError(f'incomplete remove_nav policy file: {source} (missing '
                              f'key(s) {missing})')


def check_state_dict(state: Mapping, expected: Mapping):
    """Raise ValueError naming missing, unexpected and wrongly shaped tensors."""
    problems = []
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing:
        problems.append(f'missing {missing}')
    if unexpected:
        problems.append(f'unexpected {unexpected}')
    for key in sorted(set(state) & set(expected)):
        value = state[key]
        if not isinstance(value, torch.Tensor):
            problems.append(f'{key} is a {type(value).__name__}, not a tensor')
        elif tuple(value.shape) != tuple(expected[key].shape):
            problems.append(f'{key} has shape {tuple(value.shape)}, the architecture needs '
                            f'{tuple(expected[key].shape)}')
    if problems:
        raise ValueError('; '.join(problems))


def one_line(exc: BaseException) -> str:
    """Return the message of ``exc`` on one line, at most 200 characters."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + '...'


def _load_failure(path: pathlib.Path, exc: BaseException) -> str:
    """Why ``torch.load`` could not read ``path``, in a few words."""
    try:
        with open(path, 'rb') as f:
            head = f.read(4)
    except OSError as err:
        return f'cannot read it: {err.strerror}'
    if not head:
        return 'the file is empty'
    if isinstance(exc, pickle.UnpicklingError):
        text = str(exc)
        found = re.search(r'Unsupported global: GLOBAL (\S+)', text)
        if found:
            return (f'it needs {found.group(1)} to load, which weights_only loading refuses: '
                    f'only tensors and plain values are allowed')
        found = re.search(r'WeightsUnpickler error:\s*(.+?)(?:\n\n|$)', text, re.S)
        detail = found.group(1).strip() if found else one_line(exc)
        return f'not a torch file of tensors and plain values: {detail}'
    if head.startswith(b'PK'):
        return f'corrupt or truncated torch file: {one_line(exc).split(". ")[0]}'
    return 'not a torch file: it is neither a torch zip archive nor a pickle'


__all__ = ['CheckpointError', 'FORMAT', 'FORMAT_VERSION', 'MANIFEST_KEYS', 'REQUIRED_KEYS',
           'check_format', 'check_state_dict', 'from_file_value', 'one_line', 'pack', 'read',
           'to_file_value', 'write']
