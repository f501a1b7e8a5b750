"""CommandPairing: which command the observer's Eq. 14 integrates for each state, in samples
(ROS-free: no processes, no clock)."""
from nftsmc_observer.pairing import AHEAD, KEEP, CommandPairing
from nftsmc_ros.sampling import SampleClock

MS = 1_000_000


def estimated(pairing):
    """What the node does: estimate every ready state in turn, each with its u; [(stamp, u,
    missing)]."""
    done = []
    while (sample := pairing.next_ready()) is not None:
        stamp, _ = sample
        u, missing = (None, False) if pairing.clock.last_ns is None else pairing.integrated_u()
        pairing.clock.advance(stamp)
        done.append((stamp, u, missing))
    return done


def test_lockstep_waits_for_the_command_of_the_sample_before():
    p = CommandPairing(SampleClock('lockstep', 1000.0))
    p.state(0, 'x0')
    assert estimated(p) == [(0, None, False)]            # the first needs no command
    p.state(1 * MS, 'x1')
    p.state(1 * MS, 'x1')                                # re-sent while it waits: once
    assert estimated(p) == [] and len(p.waiting) == 1
    assert p.command(0, 0.5)                             # sample 0's: sample 1 can go
    assert estimated(p) == [(1 * MS, 0.5, False)]


def test_realtime_takes_the_command_if_it_came_else_the_latest_u():
    p = CommandPairing(SampleClock('realtime', 1000.0))
    p.state(0, 'x0')
    estimated(p)
    assert not p.command(0, 0.5)                         # nothing waits in realtime
    p.state(1 * MS, 'x1')
    assert estimated(p) == [(1 * MS, 0.5, False)]
    p.latest(-2.0)                                       # e.g. the plant's safe command
    p.state(2 * MS, 'x2')                                # sample 1's command was lost
    assert estimated(p) == [(2 * MS, -2.0, True)]


def test_a_command_for_the_past_or_too_far_ahead_is_not_kept():
    p = CommandPairing(SampleClock('realtime', 1000.0))
    p.state(5 * MS, 'x5')
    estimated(p)
    p.command(4 * MS, 1.0)                               # integrated already
    p.command((5 + AHEAD + 1) * MS, 1.0)                 # for no state this run has soon
    p.command((5 + AHEAD) * MS, 2.0)
    assert p.commands == {(5 + AHEAD) * MS: 2.0}
    p.command((5 + AHEAD) * MS, 3.0)                     # the first answer counts
    assert p.commands == {(5 + AHEAD) * MS: 2.0}


def test_at_most_keep_commands_are_kept_the_oldest_going_first():
    p = CommandPairing(SampleClock('realtime', 1_000_000.0))   # AHEAD spans KEEP stamps
    p.state(0, 'x0')
    estimated(p)
    for k in range(KEEP + 1):
        p.command(k * 10, float(k))                    # all within AHEAD periods
    assert len(p.commands) == KEEP and 0 not in p.commands


def test_a_new_run_keeps_only_its_own_commands_and_restamp_moves_one():
    p = CommandPairing(SampleClock('realtime', 1000.0))
    p.state(0, 'x0')
    estimated(p)
    p.command(3 * MS, 1.0)
    p.command(9 * MS, 2.0)
    p.latest(4.0)
    p.reset(floor_ns=5 * MS)
    assert p.commands == {9 * MS: 2.0} and p.latest_u == 0.0 and p.waiting == []
    p.restamp(9 * MS, 11 * MS)
    assert p.commands == {11 * MS: 2.0}
