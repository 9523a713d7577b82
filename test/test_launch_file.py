"""
launch/remove_nav.launch.py, checked without the launch packages (they are not installed here).

The file is read with ``ast``, never imported: it must define generate_launch_description,
start every node of setup.py's NODES except the operator console, each from package
remove_nav, point at a parameter file that exists and has a block for every node it starts,
and declare the arguments docs/husky.md uses. The checker is also run on broken copies, so a
broken launch file cannot pass it.
"""

import ast

from conftest import REPO
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
import yaml

LAUNCH_FILE = REPO / 'launch' / 'remove_nav.launch.py'
PACKAGE = 'remove_nav'
# It reads instructions from its terminal, which ros2 launch does not give it.
NOT_LAUNCHED = {'operator_console'}
ARGUMENTS = {'use_simulator', 'use_sim_time', 'planner', 'scripted_operator', 'namespace',
             'params_file', 'cmd_vel_topic', 'odom_topic', 'scan_topic', 'goal_topic',
             'log_level'}


def _node_blocks(blocks):
    """``{node name: block}`` of a parameter file keyed ``name`` or ``/**/name``."""
    return {key.split('/')[-1]: block for key, block in blocks.items()}


def setup_nodes(source: str) -> set:
    """
    Return the executable names of the ``NODES`` dict literal in setup.py.

    :param source: the text of setup.py.
    """
    for statement in ast.parse(source).body:
        if isinstance(statement, ast.Assign) and isinstance(statement.value, ast.Dict) and \
                any(isinstance(t, ast.Name) and t.id == 'NODES' for t in statement.targets):
            return {_string(key) for key in statement.value.keys}
    raise AssertionError('setup.py has no NODES = {...} dict literal')


def _string(node):
    """Return the value of a string literal, else None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    return None


def _called(call: ast.Call):
    func = call.func
    if isinstance(func, ast.Name):
        return func.id
    return func.attr if isinstance(func, ast.Attribute) else None


def _parameter_files(calls, repo):
    """Find ``PathJoinSubstitution([FindPackageShare(pkg), 'config', ...])`` paths in the repo."""
    paths, problems = [], []
    for call in calls:
        if _called(call) != 'PathJoinSubstitution' or not call.args or \
                not isinstance(call.args[0], (ast.List, ast.Tuple)):
            continue
        head, *rest = call.args[0].elts
        parts = [_string(part) for part in rest]
        if 'config' not in parts:
            continue
        where = f'line {call.lineno}'
        if not (isinstance(head, ast.Call) and _called(head) == 'FindPackageShare' and
                head.args and _string(head.args[0]) == PACKAGE):
            problems.append(f'{where}: the parameter file must start with '
                            f'FindPackageShare({PACKAGE!r}), got {ast.unparse(head)}')
        if None in parts:
            problems.append(f'{where}: parameter file path parts must be string literals, got '
                            f'{ast.unparse(call.args[0])}')
            continue
        paths.append(repo.joinpath(*parts))
    return paths, problems


def launch_problems(source: str, nodes: set, repo) -> list:
    """
    List everything wrong with a launch file, one message each; empty when nothing is.

    :param source: the launch file's text.
    :param nodes: the executable names in setup.py's NODES.
    :param repo: the repository root, where the parameter file must exist.
    """
    tree = ast.parse(source)
    problems = []
    if not any(isinstance(s, ast.FunctionDef) and s.name == 'generate_launch_description'
               for s in tree.body):
        problems.append('no top-level generate_launch_description()')
    calls = [node for node in ast.walk(tree) if isinstance(node, ast.Call)]

    launched = set()
    for call in calls:
        keywords = {k.arg: k.value for k in call.keywords if k.arg is not None}
        if _called(call) != 'Node' and 'executable' not in keywords:
            continue
        where = f'line {call.lineno}'
        package, executable = keywords.get('package'), keywords.get('executable')
        if _string(package) != PACKAGE:
            problems.append(f'{where}: package must be {PACKAGE!r}, got '
                            f'{ast.unparse(package) if package else "none"}')
        if _string(executable) is None:
            problems.append(f'{where}: executable must be a string literal, got '
                            f'{ast.unparse(executable) if executable else "none"}')
        elif executable.value not in nodes:
            problems.append(f'{where}: executable {executable.value!r} is not in setup.py '
                            f'NODES {sorted(nodes)}')
        else:
            launched.add(executable.value)
    missing = sorted(nodes - NOT_LAUNCHED - launched)
    if missing:
        problems.append(f'not launched: {missing}')
    if launched & NOT_LAUNCHED:
        problems.append(f'launched, but needs a terminal: {sorted(launched & NOT_LAUNCHED)}')

    paths, path_problems = _parameter_files(calls, repo)
    problems += path_problems
    if not paths and not path_problems:
        problems.append('no parameter file PathJoinSubstitution([FindPackageShare(...), '
                        "'config', ...])")
    for path in paths:
        if not path.is_file():
            problems.append(f'parameter file {path.relative_to(repo)} does not exist')
            continue
        blocks = _node_blocks(yaml.safe_load(path.read_text()) or {})
        no_block = sorted(launched - set(blocks))
        if no_block:
            problems.append(f'parameter file {path.relative_to(repo)} has no block for '
                            f'{no_block}')

    declared = {_string(c.args[0]) for c in calls
                if _called(c) == 'DeclareLaunchArgument' and c.args}
    absent = sorted(ARGUMENTS - declared)
    if absent:
        problems.append(f'launch arguments not declared: {absent}')
    used = {_string(c.args[0]) for c in calls if _called(c) == 'LaunchConfiguration' and c.args}
    undeclared = sorted(name for name in used - declared if name is not None)
    if undeclared:
        problems.append(f'LaunchConfiguration of undeclared arguments: {undeclared}')
    return problems


@pytest.fixture(scope='module')
def nodes():
    return setup_nodes((REPO / 'setup.py').read_text())


@pytest.fixture(scope='module')
def source():
    return LAUNCH_FILE.read_text()


def test_setup_nodes_reads_the_nodes_dict(nodes):
    assert {'husky_sim', 'costmap_builder', 'policy', 'operator_console'} <= nodes


def test_the_launch_file_refers_only_to_things_that_exist(source, nodes):
    assert launch_problems(source, nodes, REPO) == []


# Each mutation of the real file must be caught, with a message naming the fault.
MUTATIONS = {
    'misspelt executable': ("executable='policy'", "executable='polcy'",
                            "executable 'polcy' is not in setup.py NODES"),
    'other package': ("package='remove_nav', executable='costmap_builder'",
                      "package='remove_navigation', executable='costmap_builder'",
                      "package must be 'remove_nav', got 'remove_navigation'"),
    'node left out': ("executable='uncertainty_monitor'", "executable='language_feedback'",
                      "not launched: ['uncertainty_monitor']"),
    'console launched': ("executable='language_feedback'", "executable='operator_console'",
                         "launched, but needs a terminal: ['operator_console']"),
    'missing parameter file': ("'config', 'remove_nav.yaml'", "'config', 'husky.yaml'",
                               'parameter file config/husky.yaml does not exist'),
    'argument renamed': ("'use_simulator', default_value", "'simulate', default_value",
                         "launch arguments not declared: ['use_simulator']"),
    'entry point renamed': ('def generate_launch_description', 'def launch_description',
                            'no top-level generate_launch_description()'),
}


@pytest.mark.parametrize('mutation', sorted(MUTATIONS))
def test_a_broken_copy_is_caught(source, nodes, mutation):
    old, new, expected = MUTATIONS[mutation]
    assert old in source, f'the mutation {mutation!r} no longer applies to the launch file'
    problems = launch_problems(source.replace(old, new, 1), nodes, REPO)
    assert any(expected in p for p in problems), problems


def test_a_bad_snippet_is_caught(nodes):
    snippet = (
        'from launch_ros.actions import Node\n'
        'def generate_launch_description():\n'
        '    return LaunchDescription([\n'
        "        Node(package='nav2_bringup', executable='planner'),\n"
        "        Node(package='remove_nav', executable=LaunchConfiguration('which')),\n"
        '    ])\n')
    problems = launch_problems(snippet, nodes, REPO)
    assert any("package must be 'remove_nav', got 'nav2_bringup'" in p for p in problems)
    assert any("executable 'planner' is not in setup.py NODES" in p for p in problems)
    assert any('executable must be a string literal' in p for p in problems)
    assert any(p.startswith('not launched: ') and 'policy' in p for p in problems)
    assert any('no parameter file' in p for p in problems)
    assert any("LaunchConfiguration of undeclared arguments: ['which']" in p for p in problems)


def test_a_parameter_file_without_a_block_for_a_launched_node_is_caught(source, nodes,
                                                                        tmp_path):
    blocks = yaml.safe_load((REPO / 'config' / 'remove_nav.yaml').read_text())
    del blocks['/**/policy']
    (tmp_path / 'config').mkdir()
    (tmp_path / 'config' / 'remove_nav.yaml').write_text(yaml.safe_dump(blocks))
    assert launch_problems(source, nodes, tmp_path) == [
        "parameter file config/remove_nav.yaml has no block for ['policy']"]


def _launch_file_function(name):
    """Compile one function of the launch file on its own (the file imports launch)."""
    tree = ast.parse(LAUNCH_FILE.read_text(), filename=str(LAUNCH_FILE))
    function = next(s for s in tree.body if isinstance(s, ast.FunctionDef) and s.name == name)
    namespace = {}
    exec(compile(ast.Module([function], type_ignores=[]), str(LAUNCH_FILE), 'exec'), namespace)
    return namespace[name]


def _flatten(mapping, prefix=''):
    for key, value in mapping.items():
        if isinstance(value, dict):
            yield from _flatten(value, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}', value


def test_any_namespace_rewrites_bare_node_names_only():
    any_namespace = _launch_file_function('any_namespace')
    block = {'ros__parameters': {'control_hz': 20.0}}
    assert any_namespace({'policy': block, '/**': block, 'a200_0000/policy': block}) == {
        '/**/policy': block, '/**': block, 'a200_0000/policy': block}


@pytest.mark.ros
def test_the_rewritten_parameter_file_reaches_nodes_in_a_namespace(tmp_path):
    # What the launch file passes its nodes: every value of config/remove_nav.yaml must reach
    # the node pushed into /a200_0000 (a bare `policy:` key would only match /policy).
    blocks = yaml.safe_load((REPO / 'config' / 'remove_nav.yaml').read_text())
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump(_launch_file_function('any_namespace')(blocks)))
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path), '-r', '__ns:=/a200_0000'],
               context=context)
    try:
        for name, block in sorted(_node_blocks(blocks).items()):
            node = Node(name, context=context,
                        automatically_declare_parameters_from_overrides=True)
            try:
                assert node.get_fully_qualified_name() == f'/a200_0000/{name}'
                got = {key: p.value for key, p in node.get_parameters_by_prefix('').items()}
                expected = dict(_flatten(block['ros__parameters']))
                assert {key: got.get(key) for key in expected} == expected, name
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_the_simulator_is_not_given_use_sim_time(source):
    import ast
    calls = [node for node in ast.walk(ast.parse(source)) if isinstance(node, ast.Call)
             and any(k.arg == 'executable' and isinstance(k.value, ast.Constant)
                     and k.value.value == 'husky_sim' for k in node.keywords)]
    assert len(calls) == 1
    # It makes sim time; on a frozen /clock its wall-clock lockstep wait would hang.
    text = ast.get_source_segment(source, calls[0])
    assert 'use_sim_time' not in text and 'parameters=[stream.name]' in text


def _defaults(source):
    """``{argument: default}`` of the launch file's DeclareLaunchArgument calls (as source)."""
    defaults = {}
    for call in ast.walk(ast.parse(source)):
        if isinstance(call, ast.Call) and _called(call) == 'DeclareLaunchArgument':
            keywords = {k.arg: k.value for k in call.keywords}
            defaults[_string(call.args[0])] = ast.unparse(keywords['default_value'])
    return defaults


def _conditions_over(source, executable):
    """Return the conditions (as source) of the Node starting ``executable`` and of its groups."""
    def walk(node, conditions):
        if isinstance(node, ast.Call):
            keywords = {k.arg: k.value for k in node.keywords}
            if 'condition' in keywords:
                conditions = conditions + [ast.unparse(keywords['condition'])]
            if _string(keywords.get('executable')) == executable:
                return conditions
        for child in ast.iter_child_nodes(node):
            found = walk(child, conditions)
            if found is not None:
                return found
        return None
    return walk(ast.parse(source), [])


def test_with_no_arguments_it_drives_the_robot_and_simulates_nothing(source):
    # A Husky owner who forgets an argument gets the robot, never a simulator beside it.
    defaults = _defaults(source)
    assert defaults['use_simulator'] == "'false'"
    assert defaults['scripted_operator'] == "'false'"
    assert defaults['use_sim_time'] == "LaunchConfiguration('use_simulator')"
    assert _conditions_over(source, 'husky_sim') == [
        "IfCondition(LaunchConfiguration('use_simulator'))"]
    assert _conditions_over(source, 'scripted_operator') == [
        "IfCondition(LaunchConfiguration('use_simulator'))",
        "IfCondition(LaunchConfiguration('scripted_operator'))"]
    assert "IfCondition(LaunchConfiguration('use_simulator'))" not in ''.join(
        _conditions_over(source, 'policy'))


def test_a_simulator_started_by_default_is_caught(source):
    broken = source.replace("'use_simulator', default_value='false'",
                            "'use_simulator', default_value='true'", 1)
    assert broken != source
    with pytest.raises(AssertionError):
        test_with_no_arguments_it_drives_the_robot_and_simulates_nothing(broken)
