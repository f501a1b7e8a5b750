"""Which command u_k the observer's Eq. 14 integrates for each state it estimates.  ROS-free:
the node hands it the commands and states it takes (nftsmc_observer.observer_node); tested
in samples without rclpy (tests/observer/test_command_pairing.py)."""

__all__ = ['CommandPairing', 'KEEP', 'AHEAD']

KEEP = 1000    # commands kept by stamp until their state is processed (1 s at 1 kHz)
# periods a command may come before its state; one stamped further ahead is for no state
# this run will have soon (a foreign writer): by then the controller has stopped waiting
# for this observer (estimate_timeout + estimate_hold periods, 60 by default)
AHEAD = 100


class CommandPairing:
    """The controller's commands by the stamp of the state each answers, and the states
    waiting for them.

    Sample k is estimated with the command of sample k-1 (the u the plant applied over the
    interval).  Lockstep: a state waits until that command is known, so the offline run is
    reproduced exactly.  Realtime: a state is estimated at once, with that command if it
    came, else the latest u (:meth:`latest`: a bare command, or the plant's safe one).

    Parameters
    ----------
    clock : SampleClock
        The observer's clock: the last sample estimated, the period, the mode.
    """

    def __init__(self, clock):
        self.clock = clock
        self.commands = {}           # stamp -> u_k of the controller_state answering it
        self.reset()

    def reset(self, floor_ns=None):
        """A new run: the commands stamped from ``floor_ns`` on (the new run's, come before
        its states) stay; None: none."""
        self.commands = {s: u for s, u in self.commands.items()
                         if floor_ns is not None and s >= floor_ns}
        self.latest_u = 0.0
        self.waiting = []            # (stamp, x) in order, until they can be estimated

    def restamp(self, old_ns, new_ns):
        """The plant resumed its run: the command kept for ``old_ns`` is for ``new_ns``."""
        if old_ns in self.commands:
            self.commands[new_ns] = self.commands.pop(old_ns)

    def latest(self, u):
        """The u Eq. 14 integrates when the command of a sample is not known."""
        self.latest_u = u

    def command(self, stamp_ns, u):
        """The controller's command for the state stamped ``stamp_ns``; True if a waiting
        state can be estimated now (:meth:`next_ready`)."""
        clock, newest = self.clock, self.clock.last_ns
        if newest is not None and (stamp_ns < newest or
                                   stamp_ns > newest + AHEAD * clock.period * 1e9):
            return False   # for a sample integrated already, or for none this run will have
        # the first answer to a sample counts: the controller re-sends the same one.  It may
        # come before its state does (this node lags): it waits here until that is estimated
        self.commands.setdefault(stamp_ns, u)
        if len(self.commands) > KEEP:
            self.commands.pop(next(iter(self.commands)))
        return bool(self.waiting) and stamp_ns == newest

    def state(self, stamp_ns, x):
        """A new state to estimate (:meth:`next_ready` says when)."""
        if self.clock.lockstep and self.waiting and stamp_ns <= self.waiting[-1][0]:
            return                   # re-sent while it waits already
        self.waiting.append((stamp_ns, x))

    def next_ready(self):
        """(stamp, x) of the next state to estimate now, or None: in lockstep once the
        command of the sample before it is known."""
        last = self.clock.last_ns
        if self.waiting and (not self.clock.lockstep or last is None or last in self.commands):
            return self.waiting.pop(0)
        return None

    def integrated_u(self):
        """(u, missing) for the state about to be estimated: the command of the sample
        before, or, if it was lost (missing True), the u held before it, as the plant held
        it (ZOH)."""
        u = self.commands.pop(self.clock.last_ns, None)
        if u is None:
            return self.latest_u, True
        self.latest_u = u
        return u, False
