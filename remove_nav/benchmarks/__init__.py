"""`remove-nav bench <what>`: each module has run(argv) -> dict, prints a table."""

import json
import pathlib


def write_json(path, results: dict):
    """Write a benchmark's results to ``path`` (``--json``), folders made; None: nothing."""
    if path:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2))
