"""The ament_python template's flake8 test: the code style ``colcon test`` checks."""

from conftest import REPO
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    from ament_flake8.main import main_with_errors

    monkeypatch.chdir(REPO)
    # The [flake8] section of setup.cfg: ament_flake8's own settings, so plain flake8 agrees.
    rc, errors = main_with_errors(argv=['--config', str(REPO / 'setup.cfg')])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
