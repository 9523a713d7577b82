"""The ament_python template's pep257 test: docstrings as ``colcon test`` checks them."""

from conftest import REPO
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    from ament_pep257.main import main

    monkeypatch.chdir(REPO)
    rc = main(argv=['.', 'test'])
    assert rc == 0, 'Found code style errors / warnings'
