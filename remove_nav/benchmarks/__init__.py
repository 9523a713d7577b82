"""`remove-nav bench <what>`: each module has run(argv) -> dict, prints a table."""

from remove_nav.core.paths import write_json

__all__ = ['write_json']
