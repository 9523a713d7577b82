"""Where the package's shipped files are, and how a result file is written."""

import functools
import json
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


def write_json(path, data, indent=2, default=None):
    """
    Write ``data`` as JSON to ``path``, its folders made; None: nothing.

    Every JSON result goes through here (a benchmark's ``--json``, the grid-world study, the
    demo's summaries, a run report, a policy's manifest), so ``--json a/b.json`` works alike
    everywhere. ``default`` converts what JSON does not know (numpy numbers: ``float``).
    """
    if path:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=indent, default=default) + '\n')
