"""Every JSON file the product writes goes through one writer, which makes the folders."""

import json

from conftest import REPO
from remove_nav.benchmarks import costmap


def test_json_into_a_folder_that_does_not_exist_yet(tmp_path):
    out = tmp_path / 'runs' / 'today' / 'costmap.json'
    result = costmap.run(['--repeats', '20', '--json', str(out)])
    assert json.loads(out.read_text()) == json.loads(json.dumps(result))


def test_no_module_writes_a_json_file_another_way():
    # Files only: payloads on topics (protocol.encode) and the LLM worker's pipe are not files.
    writers = ('json.dump(', 'write_text(json.dumps', 'open(args.json')
    writer = REPO / 'remove_nav' / 'core' / 'paths.py'
    product = [p for package in ('remove_nav', 'remove_sim')
               for p in sorted((REPO / package).rglob('*.py')) if p != writer]
    others = [str(p.relative_to(REPO)) for p in product
              if any(w in p.read_text() for w in writers)]
    assert others == []
    assert writer.read_text().count('write_text(json.dumps') == 1
