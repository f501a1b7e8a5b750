"""``nftsmc run --foxglove``: a flag, so the scenario's NAME=VALUE overrides after it stay
overrides, and a bad ``--foxglove-port`` is one line before anything starts."""
import pytest

from nftsmc_bringup.api import CliError
from nftsmc_bringup.cli import build_parser
from nftsmc_bringup.verb import run


def test_foxglove_is_a_flag_and_an_override_after_it_stays_an_override():
    args = build_parser().parse_args(['run', '--foxglove', 'reference=sine'])
    assert args.foxglove is True and args.foxglove_port == 8765
    assert 'reference=sine' in args.overrides
    args = build_parser().parse_args(['run', '--foxglove-port', '0'])
    assert args.foxglove is False and args.foxglove_port == 0


@pytest.mark.parametrize('port', ['-1', '65536'])
def test_a_port_out_of_range_is_refused_before_anything_starts(port):
    args = build_parser().parse_args(['run', '--foxglove', '--foxglove-port', port])
    with pytest.raises(CliError, match='--foxglove-port must be 0-65535'):
        run.main(args)
