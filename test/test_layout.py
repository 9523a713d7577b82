"""The dependency rule of DESIGN.md section 2: cores never touch ROS."""

import ast

from conftest import REPO

FORBIDDEN_ROOTS = ('rclpy',)


def _imports(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node.lineno


def _is_ros(module):
    root = module.split('.')[0]
    return root in FORBIDDEN_ROOTS or root.endswith('_msgs') or root == 'rcl_interfaces'


def _pure_modules():
    files = sorted((REPO / 'remove_nav' / 'core').rglob('*.py'))
    files += [p for p in sorted((REPO / 'remove_sim').rglob('*.py')) if p.name != 'sim_node.py']
    return files


def test_pure_modules_exist():
    names = {p.name for p in _pure_modules()}
    assert 'settings.py' in names and 'world.py' in names


def test_core_and_sim_never_import_ros():
    offenders = [f'{p.relative_to(REPO)}:{line} imports {mod}'
                 for p in _pure_modules() for mod, line in _imports(p) if _is_ros(mod)]
    assert offenders == []


def test_the_rule_catches_a_ros_import(tmp_path):
    bad = tmp_path / 'bad.py'
    bad.write_text('import numpy\nfrom sensor_msgs.msg import LaserScan\nimport rclpy.node\n')
    assert [m for m, _ in _imports(bad) if _is_ros(m)] == ['sensor_msgs.msg', 'rclpy.node']
