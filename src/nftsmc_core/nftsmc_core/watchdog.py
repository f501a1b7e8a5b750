"""The plant's command watchdog, counted in the samples it sends (docs/reliability.md).

One class for the plant node and for :func:`nftsmc_core.sim.simulate`'s outage replay, so
the offline run cannot drift from the node.  Free of ROS and of clocks: the caller says
when a sample goes out and when a valid command came.
"""

__all__ = ['CommandWatchdog']


class CommandWatchdog:
    """Safe command once ``timeout`` samples went out without a valid command.

    Counted in samples the plant sent, not in wall time: a stall of the plant's own
    process is not the controller's silence.  Armed by the first valid command of a run
    (before it, the loop is starting); ``timeout`` 0 turns it off.  In samples: with the
    last valid command answering sample ``j - 1``, samples ``j .. j + timeout - 1`` go out
    on the held u and the safe command acts from sample ``j + timeout``.

    Parameters
    ----------
    timeout : int
        Samples sent without a valid command before the safe command (0: never).  The
        caller may change it at any time (a live parameter).

    Attributes
    ----------
    armed : bool
        A valid command came in this run.
    unanswered : int
        Samples sent since the last valid command.
    safe : bool
        The safe command is applied.
    stopped : bool
        The controller was stopped on purpose (:meth:`stop`), until its next command.
    timeouts : int
        Times the timeout applied the safe command, over the plant's life.
    """

    def __init__(self, timeout):
        self.timeout = timeout
        self.timeouts = 0
        self.reset()

    def reset(self):
        """A new run: disarmed until its first valid command."""
        self.armed = False
        self.unanswered = 0
        self.safe = False
        self.stopped = False

    def send(self):
        """A sample goes out now.

        Returns
        -------
        bool
            True if the safe command applies from it on (the interval up to it ran on the u held
            before).
        """
        timed_out = (self.armed and bool(self.timeout) and self.unanswered >= self.timeout)
        fire = not self.safe and (self.stopped or timed_out)
        if fire:
            self.safe = True
            self.timeouts += not self.stopped
        self.unanswered += 1
        return fire

    def command(self):
        """A valid command came.

        Returns
        -------
        bool
            True if it lifts the safe command.
        """
        lifted = self.safe
        self.armed, self.unanswered, self.safe, self.stopped = True, 0, False, False
        return lifted

    def stop(self):
        """The controller stopped on purpose (a deactivated controller says so): the safe
        command applies from the next sample sent, without waiting for the timeout."""
        self.stopped = True
