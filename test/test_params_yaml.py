"""config/remove_nav.yaml mirrors the settings dataclasses exactly (DESIGN.md section 2)."""

import importlib

from conftest import REPO
import pytest
from remove_nav.core.settings import ConfigError, flat_fields
import yaml

# node name -> (module, settings class); a node added to setup.py must be listed here.
NODE_SETTINGS = {
    'husky_sim': ('remove_sim.sim_node', 'SimNodeConfig'),
    'scripted_operator': ('remove_sim.sim_node', 'OperatorNodeConfig'),
    'costmap_builder': ('remove_nav.nodes.costmap_builder', 'CostmapNodeConfig'),
    'policy': ('remove_nav.nodes.policy', 'PolicyNodeConfig'),
    'uncertainty_monitor': ('remove_nav.nodes.uncertainty_monitor', 'MonitorNodeConfig'),
    'language_feedback': ('remove_nav.nodes.language_feedback', 'LanguageNodeConfig'),
    'dwa_baseline': ('remove_nav.nodes.dwa_baseline', 'DWANodeConfig'),
}


def _flatten(mapping, prefix=''):
    for key, value in mapping.items():
        if isinstance(value, dict):
            yield from _flatten(value, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}', value


@pytest.fixture(scope='module')
def params_file():
    data = yaml.safe_load((REPO / 'config' / 'remove_nav.yaml').read_text())
    assert all(key.startswith('/**/') for key in data), 'blocks must reach namespaced nodes'
    return {key[len('/**/'):]: value for key, value in data.items()}


def _settings_class(node):
    module, cls = NODE_SETTINGS[node]
    return getattr(importlib.import_module(module), cls)


def test_every_node_has_a_block(params_file):
    assert sorted(params_file) == sorted(NODE_SETTINGS)


@pytest.mark.parametrize('node', sorted(NODE_SETTINGS))
def test_yaml_keys_match_the_dataclass(params_file, node):
    cls = _settings_class(node)
    in_yaml = dict(_flatten(params_file[node]['ros__parameters']))
    in_yaml.pop('use_sim_time', None)
    in_class = {name for name, _, _ in flat_fields(cls)}
    assert set(in_yaml) == in_class, (
        f'missing from YAML: {sorted(in_class - set(in_yaml))}; '
        f'unknown in YAML: {sorted(set(in_yaml) - in_class)}')


@pytest.mark.parametrize('node', sorted(NODE_SETTINGS))
def test_yaml_values_are_the_defaults(params_file, node):
    # The node's defaults and the file agree, so running without --params-file behaves as
    # the file says; a value the dataclass rejects fails here too.
    block = dict(params_file[node]['ros__parameters'])
    block.pop('use_sim_time', None)
    cls = _settings_class(node)
    from_yaml = cls.from_mapping(block, f'remove_nav.yaml:{node}')
    assert from_yaml == cls()


def test_a_bad_value_is_named():
    cls = _settings_class('husky_sim')
    with pytest.raises(ConfigError, match=r'real_time_factor must be in \[0.0, 1000.0\], got -1'):
        cls.from_mapping({'real_time_factor': -1.0})
    with pytest.raises(ConfigError, match=r"unknown SimNodeConfig setting\(s\) \['real_time'\]"):
        cls.from_mapping({'real_time': 1.0})
