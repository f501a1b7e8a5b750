"""Inputs a user writes naturally, and edges a review found: exponent floats, short runs,
an unstable filter constant, strict JSON."""
import json

import numpy as np
import pytest

from nftsmc_analysis.report import write_json
from nftsmc_bringup.api.scenario import parse_override, read_yaml
from nftsmc_bringup.cli import main
from nftsmc_core.params import for_example, validate


@pytest.mark.parametrize('text, value', [('w_min=1e-6', 1e-6), ('w_min=2E-3', 2e-3),
                                         ('kappa=+3e0', 3.0), ('gamma=1.5e+1', 15.0)])
def test_exponent_floats_are_numbers(text, value):
    assert parse_override(text)[1] == value


def test_params_file_with_exponent_float_is_read(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('controller:\n  ros__parameters:\n    w_min: 1e-6\n')
    out = tmp_path / 'out'
    assert main(['simulate', '--params', str(path), '--duration', '1.5', '--out', str(out)]) == 0
    assert json.loads((out / 'metrics.json').read_text())['run']['params']['w_min'] == 1e-6
    assert read_yaml('a: 1e-6')['a'] == 1e-6


def test_filter_constant_shorter_than_a_sample_is_rejected():
    with pytest.raises(ValueError, match='shorter than one sample period'):
        validate({**for_example(1), 'tau_d': 0.0004})
    validate({**for_example(1), 'tau_d': 0.001})                  # one period: admissible
    with pytest.raises(ValueError, match='tau_d'):
        validate({**for_example(1), 'rate_hz': 50.0})             # 10 ms filter at 20 ms


def test_run_shorter_than_the_observer_transient_reports_without_error(tmp_path, capsys):
    assert main(['simulate', '--duration', '0.5', '--out', str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / 'metrics.json').read_text())['metrics']
    assert metrics['rms_observer_error_filtered'] is None
    assert 'n/a' in capsys.readouterr().out


def test_metrics_json_is_strict_json_with_non_finite_values(tmp_path):
    path = tmp_path / 'm.json'
    write_json(path, {'a': float('inf'), 'b': [1.0, float('nan')], 'c': {'d': 2}})
    assert json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(c)) == {
        'a': None, 'b': [1.0, None], 'c': {'d': 2}}
    assert np.isfinite(json.loads(path.read_text())['b'][0])
