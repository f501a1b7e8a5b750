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


def test_frames_are_ranked_by_inclusive_share_with_their_self_share(tmp_path):
    path = tmp_path / 'spy.txt'
    path.write_text('main (a.py:1);spin (b.py:9);on_tick (c.py:3);rk4 (sim.py:70) 6\n'
                    'main (a.py:1);spin (b.py:9);on_tick (c.py:3) 1\n'
                    'main (a.py:1);spin (b.py:12) 3\n\n')
    stacks = profile.read_collapsed(path)
    assert stacks[1] == (['main (a.py:1)', 'spin (b.py:9)', 'on_tick (c.py:3)'], 1)
    rows = profile.table(stacks, 4).splitlines()[1:]
    assert [row.split()[:2] for row in rows] == [['100.0%', '0.0%'], ['100.0%', '30.0%'],
                                                ['70.0%', '10.0%'], ['60.0%', '60.0%']]
    assert rows[1].endswith('spin (b.py)') and rows[3].endswith('rk4 (sim.py)')
