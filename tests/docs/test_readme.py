"""The README's promises: its parameter table is the schema's, its plant example runs."""
import json
import pathlib
import re

import numpy as np

from nftsmc_bringup.cli import main
from nftsmc_core.params import markdown_table

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = (ROOT / 'README.md').read_text()


def test_readme_parameter_table_is_generated_from_the_schema():
    section = README.split('<!-- params:begin -->\n', 1)[1].split('\n<!-- params:end -->', 1)[0]
    assert section == markdown_table()


def test_readme_user_plant_example_simulates(tmp_path, monkeypatch):
    code = re.search(r'```python\n# my_plants.py\n(.*?)```', README, re.S).group(1)
    (tmp_path / 'my_plants.py').write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / 'out'
    status = main(['simulate', '--plant', 'my_plants:make', '--duration', '3', '--out', str(out)])
    assert status == 0
    metrics = json.loads((out / 'metrics.json').read_text())['metrics']
    assert np.isfinite(metrics['x_final_norm'])
    assert metrics['x_final_norm'] < 0.1          # the law also stabilises a user plant
    assert (out / 'states.png').stat().st_size > 0


def test_readme_commands_exist():
    for script in ('scripts/run.sh', 'scripts/test.sh', 'scripts/bootstrap.sh'):
        assert script in README or script == 'scripts/bootstrap.sh'
        assert (ROOT / script).is_file()
    assert 'bash scripts/test.sh' in (ROOT / '.ci' / 'run').read_text()
