"""The benchmarks stay runnable: bad options are one-line errors, and the simulator
benchmark prints its tables (its figures themselves are not judged: they are benchmarks)."""
import functools
import subprocess

import pytest

from benchmarks import alloc, dashboard, loop, loss, record, sim, soak


@pytest.mark.parametrize('main, argv', [
    (loss.main, ['--drop-rates', '1.5']),
    (loss.main, ['--repeats', '0']),
    (loss.main, ['--hold', '-1']),
    (alloc.main, ['--messages', '0']),
    (sim.main, ['--runs', '0']),
    (sim.main, ['--duration', '1e-9']),
    (record.main, ['--samples', 'many']),
    (loop.main, ['--rates']),
    (soak.main, ['--minutes', 'x']),
    (soak.main, ['--rate', '-5']),
    (loop.main, ['--duration', '0']),
    (dashboard.main, ['--repeats', '0']),
    (dashboard.main, ['--rate', 'fast']),
])
def test_a_bad_option_is_one_error_line_and_exit_status_2(main, argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert len(err.splitlines()) == 1 and err.startswith('scripts/bench.sh '), err
    assert ': error: ' in err


def test_the_simulator_benchmark_prints_its_tables(capsys, monkeypatch):
    # The per-sample table times each part with timeit (2000 calls x 7 repeats by default:
    # 168,000 calls, nearly all of this test).  Its figures are not judged, so each part is
    # timed on 5 calls x 7 repeats here: the same code path, every row of the table.
    monkeypatch.setattr(sim, '_per_sample_us', functools.partial(sim._per_sample_us, number=5))
    # The cold compilation is a process of its own compiling the kernel from an empty cache
    # (10-30 s); tests/core/test_kernel.py runs that case.  Here it is a figure of 12.5 s.
    monkeypatch.setattr(sim, '_cold_compile', lambda: 12.5)
    with pytest.raises(SystemExit) as exit_:
        sim.main(['--runs', '3', '--duration', '0.05', '--ivp-duration', '0.01'])
    out = capsys.readouterr().out
    assert exit_.value.code == 0
    assert '| batch: RK4 ZOH, vectorised | 3 |' in out
    assert '| batch: compiled kernel | 3 |' in out
    assert 'its compilation from an empty cache 12.5 s' in out
    assert 'the same runs settled' in out           # the kernel's settle times, checked
    assert '### Per sample, one run' in out
    for example in (1, 2):
        for part in ('controller', 'observer', 'plant'):
            assert f'| {example} | {part} | ' in out, (example, part)
    assert 'Goals met.' in out or 'Goals NOT met.' in out
    assert 'Machine: Python' in out


def test_bench_sh_without_a_known_name_is_an_error():
    result = subprocess.run(['bash', 'scripts/bench.sh', 'fast'], capture_output=True,
                            text=True)
    assert result.returncode == 2
    assert 'one of: sim record loop soak loss alloc' in result.stderr
