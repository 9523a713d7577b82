"""`remove-nav bench graph`: the interface its acceptance check reads, on a short run."""

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]


def test_bench_graph_writes_every_config_and_node(tmp_path):
    path = tmp_path / 'graph.json'
    done = subprocess.run([sys.executable, '-m', 'remove_nav', 'bench', 'graph',
                           '--seconds', '4', '--warm-up', '10', '--json', str(path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads(path.read_text())
    assert set(data['configs']) == {'processes', 'one_process', 'lockstep_demo'}
    assert data['configs']['lockstep_demo']['real_time_factor'] > 0
    for name in ('processes', 'one_process'):
        config = data['configs'][name]
        assert 0 < config['cpu_fraction'] < 2.0 and config['rss_mb'] > 50
        assert config['commands_while_driving'] > 0 and config['gap_p99_ms'] >= 49.0
    assert set(data['nodes']) == {'husky_sim', 'costmap_builder', 'policy',
                                  'uncertainty_monitor', 'language_feedback'}
    for node in data['nodes'].values():
        assert 0 <= node['cpu_fraction'] < 1.0 and node['rss_mb'] > 20
    assert 'remove_nodes_cpu_fraction' in data['targets']
