"""The realtime plant's acceptance of commands, in stamps and periods (no ROS, no clock)."""
import pytest

from nftsmc_plant.commands import IN_TIME, LATE, REFUSED, CommandAcceptance

MS = 1_000_000                      # one period at 1 kHz, in ns
FRAME = 'nftsmc'


@pytest.fixture
def commands():
    commands = CommandAcceptance(1000.0, FRAME)
    for k in range(10, 15):         # samples 10 .. 14 sent (ms of the plant's clock)
        commands.sent(k * MS)
    return commands


@pytest.mark.parametrize('stamp, frame, size, now, max_age, verdict', [
    (14 * MS, FRAME, 6, 14 * MS, 5, IN_TIME),
    (13 * MS, FRAME, 6, 14 * MS, 5, LATE),        # a newer sample went out before it came
    (9 * MS, FRAME, 6, 14 * MS, 0, REFUSED),      # before the run's first sample
    (15 * MS, FRAME, 6, 14 * MS, 5, REFUSED),     # from the future
    (10 * MS, FRAME, 6, 16 * MS, 5, REFUSED),     # six periods old: over max_age
    (11 * MS, FRAME, 6, 16 * MS, 5, LATE),        # five: at the limit
    (10 * MS, FRAME, 6, 60 * MS, 0, LATE),        # max_age 0: no limit
    (14 * MS, 'other', 6, 14 * MS, 5, REFUSED),   # a foreign frame
    (14 * MS, FRAME, 3, 14 * MS, 5, REFUSED),     # not a controller_state
])
def test_a_stamped_command_is_judged_by_the_sample_it_answers(commands, stamp, frame, size,
                                                                 now, max_age, verdict):
    assert commands.judge(stamp, frame, size, now, max_age) == verdict


def test_nothing_is_accepted_before_the_first_sample_of_a_run():
    commands = CommandAcceptance(1000.0, FRAME)
    assert commands.judge(0, FRAME, 6, 0, 0) == REFUSED
    commands.sent(3 * MS)
    assert commands.judge(3 * MS, FRAME, 6, 3 * MS, 0) == IN_TIME
    commands.reset()                                   # a new run
    assert commands.judge(3 * MS, FRAME, 6, 4 * MS, 0) == REFUSED


def test_a_sample_is_unanswered_when_the_next_goes_out_before_a_command_for_it():
    commands = CommandAcceptance(1000.0, FRAME)
    unanswered = [commands.sent(0)]                    # not counted before a command came
    unanswered.append(commands.sent(MS))
    commands.answered(MS)
    unanswered.append(commands.sent(2 * MS))           # sample 1 answered
    unanswered.append(commands.sent(3 * MS))           # sample 2 not
    commands.answered(2 * MS)                          # a late command for 2: 3 still open
    unanswered.append(commands.sent(4 * MS))
    commands.answered(4 * MS)
    commands.answered(3 * MS)                          # older than the newest answered
    unanswered.append(commands.sent(5 * MS))
    assert unanswered == [False, False, False, True, True, False]


def test_a_bare_command_answers_the_newest_sample_sent():
    commands = CommandAcceptance(1000.0, FRAME)
    commands.answered()                                # nothing sent yet: nothing answered
    assert commands.sent(0) is False and commands.sent(MS) is False
    commands.answered()
    assert commands.sent(2 * MS) is False and commands.sent(3 * MS) is True


def test_the_safe_notice_says_why_and_carries_what_the_status_needs():
    from nftsmc_plant.commands import safe_notice
    values = {'safe_command': 'zero', 'command_timeout': 50.0}
    line, fields = safe_notice(values, 0.0, 1.25, 101.0, 1)
    assert line.startswith('no command for 101.0 ms (command_timeout = 50 periods) at t = 1.250')
    assert fields == {'reason': 'no command', 'silent_ms': 101.0, 't': 1.25,
                      'safe_command': 'zero', 'u': 0.0, 'timeouts': 1}
    line, fields = safe_notice({**values, 'safe_command': 'hold'}, 0.3, 2.0, None, 0)
    assert line == ('the controller is inactive at t = 2.000 s: applying the safe command '
                    'hold (u = 0.3)')
    assert fields['reason'] == 'controller inactive' and 'silent_ms' not in fields
