"""benchmarks/tune.py stays runnable (its figures are not judged: it is a benchmark)."""
import pytest

from benchmarks import tune


def test_the_tuner_benchmark_prints_its_tables(capsys):
    # runs of 10 samples (1 kHz): every path and table of the benchmark all the same
    with pytest.raises(SystemExit) as exit_:
        tune.main(['--evaluations', '2', '--runs', '2', '--batch-sizes', '2', '4',
                   '--duration', '0.01'])
    out = capsys.readouterr().out
    assert exit_.value.code == 0
    assert '| one process |' in out and '| LocalCluster, 2 workers (' in out
    assert '| 4 |' in out and 'Machine: Python' in out


@pytest.mark.parametrize('argv', [['--evaluations', '0'], ['--duration', '-1'],
                                  ['--batch-sizes']])
def test_a_bad_option_is_one_error_line_and_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        tune.main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.splitlines()) == 1 and ': error: ' in err
