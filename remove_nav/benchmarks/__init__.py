"""`remove-nav bench <what>`: each module has run(argv) -> dict, prints a table."""

import json
import pathlib


def write_json(path, results, indent=2):
    """
    Write a benchmark's results to ``path`` (``--json``), its folders made; None: nothing.
    Every benchmark writes its JSON here, so ``--json a/b.json`` works for all of them.
    """
    if path:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=indent) + '\n')
