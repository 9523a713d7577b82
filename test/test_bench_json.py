"""Every benchmark's ``--json`` goes through one writer, which makes the folders it names."""

import json
import pathlib

from conftest import REPO
from remove_nav.benchmarks import costmap


def test_json_into_a_folder_that_does_not_exist_yet(tmp_path):
    out = tmp_path / 'runs' / 'today' / 'costmap.json'
    result = costmap.run(['--repeats', '20', '--json', str(out)])
    assert json.loads(out.read_text()) == json.loads(json.dumps(result))


def test_no_benchmark_writes_its_json_another_way():
    folder = REPO / 'remove_nav' / 'benchmarks'
    others = [p.name for p in sorted(folder.glob('*.py')) if p.name != '__init__.py'
              and ('json.dump' in p.read_text() or 'open(args.json' in p.read_text())]
    assert others == []
    assert pathlib.Path(folder / '__init__.py').read_text().count('json.dumps') == 1
