"""The profile benchmark's command line and its reading of py-spy's collapsed stacks."""
import pytest

from benchmarks import profile


@pytest.mark.parametrize('argv, words', [(['--seconds', '0'], 'must be >= 1'),
                                         (['--rate', 'fast'], '--rate'),
                                         (['--seconds', '9', '--duration', '10'],
                                          'needs a --duration of at least 11')])
def test_a_bad_option_is_one_error_line_and_exit_status_2(argv, words, capsys):
    with pytest.raises(SystemExit) as exit_:
        profile.main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.splitlines()) == 1 and words in err, err


def test_frames_are_ranked_by_self_share_of_the_busy_samples(tmp_path):
    path = tmp_path / 'spy.txt'
    path.write_text('main (a.py:1);spin (b.py:9);on_tick (c.py:3);rk4 (sim.py:70) 6\n'
                    'main (a.py:1);spin (b.py:9);on_tick (c.py:3) 1\n'
                    'main (a.py:1);spin (b.py:12);0x7f00 (librcl.so) 3\n'
                    'main (a.py:1);spin (b.py:12);pthread_cond_timedwait (libc.so.6) 10\n\n')
    stacks = profile.read_collapsed(path)
    assert stacks[1] == (['main (a.py:1)', 'spin (b.py:9)', 'on_tick (c.py:3)'], 1)
    lines = profile.table(stacks, 3).splitlines()
    assert lines[0] == '  busy 50% of the samples (the rest wait for work)'
    assert [row.split()[:2] for row in lines[2:]] == [['60.0%', '60.0%'], ['30.0%', '30.0%'],
                                                     ['10.0%', '70.0%']]
    assert [row.split('  ')[-1] for row in lines[2:]] == ['rk4 (sim.py)', '[librcl.so]',
                                                          'on_tick (c.py)']
