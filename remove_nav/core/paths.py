"""Where the package's shipped files are, from a source checkout or a colcon install."""

import functools
import pathlib

_HERE = pathlib.Path(__file__).resolve()


@functools.lru_cache(maxsize=None)
def config_dir() -> pathlib.Path:
    """
    Return the ``config/`` folder.

    The repository's in a checkout or editable install, else
    ``<prefix>/share/remove_nav/config`` of the colcon (or pip) install this module lives in.
    """
    repo_config = _HERE.parents[2] / 'config'
    if (repo_config / 'actions').is_dir():
        return repo_config
    for parent in _HERE.parents:
        candidate = parent / 'share' / 'remove_nav' / 'config'
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f'cannot find remove_nav config/ beside {_HERE}: reinstall the package '
        '(colcon build, or pip install -e . in the repository)')
