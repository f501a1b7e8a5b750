"""The benchmarks stay runnable: bad options are one-line errors, and the simulator
benchmark prints its tables (its figures themselves are not judged: they are benchmarks)."""
import functools
import subprocess

import pytest

from benchmarks import alloc, dashboard, loop, loss, record, sim, soak, starts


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
    (starts.main, ['--runs', '0']),
    (starts.main, ['--rate', '-500']),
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
    # one verdict, whichever this host earns (test_the_per_sample_verdict_follows_its_goals)
    assert out.count('Goals met.') + out.count('Goals NOT met.') == 1
    assert 'Machine: Python' in out


def test_the_per_sample_verdict_follows_its_goals(monkeypatch):
    figures = {'controller': sim.SAMPLE_GOALS_US['controller'], 'observer': 1e6,
               'plant': sim.SAMPLE_GOALS_US['plant'] - 1.0}       # observer: no goal
    monkeypatch.setattr(sim, '_per_sample_us', lambda example, as_arrays: dict(figures))
    assert sim._per_sample_report().endswith('Goals met.')
    figures['plant'] = sim.SAMPLE_GOALS_US['plant'] + 1.0
    assert sim._per_sample_report().endswith('Goals NOT met.')


def test_bench_sh_without_a_known_name_is_an_error():
    result = subprocess.run(['bash', 'scripts/bench.sh', 'fast'], capture_output=True,
                            text=True)
    assert result.returncode == 2
    assert 'one of: sim record loop soak loss alloc tune dashboard foxglove profile starts' in result.stderr


def start_document(gap=1.5, unanswered=2, fallbacks=0, settle=4.58, offline=4.58):
    """A metrics.json of one start, as nftsmc run writes it (the keys starts reads)."""
    return {'metrics': {'settle_time': settle},
            'reference': {'metrics': {'settle_time': offline}},
            'loop': {'longest_gap_periods': {'state': gap, 'estimate': 1.2,
                                             'controller_state': 1.3}},
            'diagnostics': {'plant': {'last': {'samples_total': 1000,
                                               'unanswered_total': unanswered},
                                      'worst_late_share': 0.004},
                            'controller': {'last': {'fallbacks_total': fallbacks}}}}


def test_a_start_is_judged_by_its_worst_gap_unanswered_share_fallbacks_and_settle():
    figures = starts.start_figures(start_document())
    assert figures['gaps']['state'] == 1.5 and figures['unanswered'] == 0.002
    assert figures['worst_second'] == 0.004
    assert starts.meets_goals(figures) == ''
    assert starts.meets_goals(starts.start_figures(start_document(gap=167.4))) == \
        'state gap 167.4'
    assert starts.meets_goals(starts.start_figures(start_document(unanswered=10))) == \
        'unanswered 1.00%'
    assert starts.meets_goals(starts.start_figures(start_document(fallbacks=2))) == \
        '2 fallback changes'
    assert starts.meets_goals(starts.start_figures(start_document(settle=5.11))) == 'settle'
    assert starts.meets_goals(starts.start_figures(start_document(settle=None))) == 'settle'
