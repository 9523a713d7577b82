"""The package builds with colcon and its executables start the way ``ros2 run`` starts them."""

import os
import pathlib
import shutil
import subprocess
import sys

from conftest import REPO
import pytest

pytestmark = pytest.mark.slow


def _node_names():
    namespace = {}
    source = (REPO / 'setup.py').read_text()
    exec(compile(source.split('setup(\n')[0], 'setup.py', 'exec'), namespace)
    return sorted(namespace['NODES'])


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    work = tmp_path_factory.mktemp('colcon')
    src = work / 'src' / 'remove_nav'
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        '.venv*', '.git', 'build', 'install', 'log', 'runs', '__pycache__', '*.egg-info',
        '.pytest_cache', 'bench_results'))
    colcon = pathlib.Path(sys.executable).parent / 'colcon'
    result = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src', '--event-handlers', 'console_direct-'],
        cwd=work, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return work / 'install'


def test_every_node_executable_lands_where_ros2_run_looks(colcon_install):
    lib = colcon_install / 'remove_nav' / 'lib' / 'remove_nav'
    missing = [n for n in _node_names() if not (lib / n).is_file()]
    assert missing == [], f'not installed in {lib}: {missing}'
    share = colcon_install / 'remove_nav' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'remove_nav').is_file()
    assert (share / 'remove_nav' / 'package.xml').is_file()
    assert (share / 'remove_nav' / 'config' / 'remove_nav.yaml').is_file()
    assert (share / 'remove_nav' / 'config' / 'scenarios' / 'scenario2.yaml').is_file()


def test_a_node_starts_after_sourcing_the_install(colcon_install, tmp_path):
    env = dict(os.environ)
    env['PATH'] = f'{pathlib.Path(sys.executable).parent}:{env["PATH"]}'
    # From outside the repository, so the installed copy (and its share/ config) is used.
    # What `ros2 run remove_nav husky_sim` does: find the executable under lib/<package>.
    script = (f'source {colcon_install}/setup.bash && '
              'exec timeout -s INT 8 "$AMENT_PREFIX_PATH/lib/remove_nav/husky_sim" '
              '--ros-args -p scenario:=tree -p real_time_factor:=4.0')
    result = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=60)
    log = result.stdout + result.stderr
    assert "scenario 'tree'" in log, log[-3000:]
    assert 'Traceback' not in log, log[-3000:]
