"""The plant's command watchdog, in samples (no clock, no ROS): the plant node and the
offline replay share it."""
import pytest

from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import ControllerOutage, simulate
from nftsmc_core.watchdog import CommandWatchdog


def run(watchdog, answered):
    """Send one sample per entry of ``answered``; a command follows those marked True.
    Returns the indices of the samples the safe command starts with."""
    return [k for k, answer in enumerate(answered)
            if (watchdog.send(), answer and watchdog.command())[0]]


def test_the_safe_command_acts_from_the_timeout_th_sample_sent_unanswered():
    watchdog = CommandWatchdog(3)
    # answered 0..4, silent from sample 5: samples 5, 6, 7 go out on the held u
    assert run(watchdog, [True] * 5 + [False] * 10) == [8]
    assert watchdog.safe and watchdog.unanswered == 10 and watchdog.timeouts == 1


def test_it_fires_once_an_outage_and_a_valid_command_lifts_it():
    watchdog = CommandWatchdog(2)
    assert run(watchdog, [True, False, False, False, False]) == [3]
    assert watchdog.command() is True and not watchdog.safe      # lifted
    assert watchdog.command() is False                           # nothing to lift
    assert run(watchdog, [False, False, False]) == [2] and watchdog.timeouts == 2


def test_it_is_armed_by_the_first_command_of_a_run():
    watchdog = CommandWatchdog(2)
    assert run(watchdog, [False] * 10) == []            # the loop still starting
    assert run(watchdog, [True, False, False, False]) == [3]
    watchdog.reset()                                    # a new run: disarmed again
    assert not watchdog.safe and run(watchdog, [False] * 10) == []
    assert watchdog.timeouts == 1                       # over the plant's life


@pytest.mark.parametrize('timeout', [0, 1])
def test_timeout_zero_is_off_and_one_is_the_next_sample(timeout):
    watchdog = CommandWatchdog(timeout)
    assert run(watchdog, [True, False, False]) == ([] if timeout == 0 else [2])


def test_a_timeout_changed_meanwhile_counts_the_samples_already_sent():
    watchdog = CommandWatchdog(50)
    assert run(watchdog, [True] + [False] * 5) == []
    watchdog.timeout = 4                       # a live change: 5 went out unanswered
    assert run(watchdog, [False]) == [0]


def test_the_offline_replay_applies_the_safe_command_from_the_same_sample():
    values = validate({**for_example(1), 'command_timeout': 7, 'safe_command': 'zero'})
    trace = simulate(EXAMPLES[1](), values, duration=0.1, outages=[ControllerOutage(40)])
    # the plant holds the last command's u over the intervals after samples 40 .. 46, and
    # zero from sample 40 + 7 on: the state moves apart from sample 48
    watchdog = CommandWatchdog(7)
    safe = run(watchdog, [k < 40 for k in range(trace.t.size)])
    assert safe == [47]
    held = simulate(EXAMPLES[1](), {**values, 'command_timeout': 0}, duration=0.1,
                    outages=[ControllerOutage(40)])
    assert (trace['x3'][:48] == held['x3'][:48]).all() and trace['x3'][48] != held['x3'][48]
