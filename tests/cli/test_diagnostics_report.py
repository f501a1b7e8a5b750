"""What `nftsmc run` and `analyze` make of the nodes' /diagnostics in a bag (no processes)."""
import types

from nftsmc_analysis.recording import diagnostics_lines, diagnostics_summary


def status(level, samples, late, unanswered, message='', **totals):
    return {'level': level, 'message': message, 'samples': samples, 'late': late,
            'unanswered': unanswered, **totals}


def test_the_worst_second_of_the_plant_and_its_run_totals_are_reported():
    run = types.SimpleNamespace(diagnostics={
        'plant': [status('OK', 1000, 0, 0),
                  status('WARN', 1000, 30, 42, 'the rate does not hold'),
                  status('OK', 1000, 1, 2, late_total=31, unanswered_total=44,
                         samples_total=3000, timeouts_total=0)],
        'controller': [status('OK', 1000, 0, 0)]})
    summary = diagnostics_summary(run)
    assert summary['plant']['worst'] == 'WARN'
    assert summary['plant']['worst_late_share'] == 0.042
    assert summary['controller'] == {'worst': 'OK', 'worst_message': '',
                                     'last': run.diagnostics['controller'][0]}
    lines = diagnostics_lines(summary, 1000.0)
    assert lines[0] == ('  diagnostics: controller OK, plant OK (worst WARN: the rate does '
                        'not hold)')
    assert lines[1] == ('  at the plant: 44 of 3000 samples not answered before the next '
                        '(1.47%; 31 commands came after it), 0 safe command(s)')
    assert lines[2].startswith('  the loop did not hold 1000 Hz on this machine: up to 4.2% ')
    assert '958 answered in time' in lines[2]


def test_a_loop_that_held_its_rate_says_nothing_more_and_no_diagnostics_nothing():
    run = types.SimpleNamespace(diagnostics={'plant': [status(
        'OK', 1000, 5, 9, late_total=5, unanswered_total=9, samples_total=1000,
        timeouts_total=0)]})
    lines = diagnostics_lines(diagnostics_summary(run), 1000.0)
    assert len(lines) == 2 and '(0.90%;' in lines[1]
    assert diagnostics_lines(diagnostics_summary(types.SimpleNamespace(diagnostics={})),
                             1000.0) == []
