"""The controller's pairing of each state sample with the observer's estimate, and what it
says of a fallback.  ROS-free: the node hands it its inputs by method calls and acts on the
:class:`Answer` it returns (nftsmc_controller.controller_node); tested in samples without
rclpy (tests/controller/test_estimate_pairing.py)."""
import math
from typing import NamedTuple

__all__ = ['Answer', 'EstimatePairing', 'FallbackNotice',
           'RECEIVED', 'COMPLETED', 'HELD', 'WITHOUT']

RECEIVED, COMPLETED, HELD, WITHOUT = 'received', 'completed', 'held', 'without'


class Answer(NamedTuple):
    """A state the law answers now, and with which estimate."""
    stamp_ns: int
    x: tuple
    #: its own (RECEIVED), the last answered sample's to complete from (COMPLETED), the
    #: newest (HELD), or None (WITHOUT)
    estimate: object
    source: str

class EstimatePairing:
    """Which estimate the controller's law runs on for each state sample, or wait.

    Fed the controller's inputs in the order they arrive (:meth:`state`, :meth:`estimate`),
    it returns, each time a state can be answered, the :class:`Answer`; otherwise None
    (wait).  The rules, for the newest state not yet answered (stamp ``stamp_ns``):

    * RECEIVED: the observer's estimate of ``stamp_ns`` came.
    * COMPLETED: the observer's estimate of the last sample answered came, its z and d̂ are
      finite within ±``limit``, the observer's parameters are known
      (:meth:`observer_configured`) and
      it estimated no state between that this controller did not answer: the controller
      completes the observer's step for ``stamp_ns`` itself (docs/theory.md §6).
    * WITHOUT at once if ``use_observer`` is off;
    * otherwise wait, in lockstep always; in realtime until the newest estimate is more than
      ``estimate_timeout`` periods older than the state, or ``estimate_timeout`` states in
      a row went unanswered (the observer lags): then HELD, the newest estimate, while it
      is at most ``estimate_timeout + estimate_hold`` periods old, else WITHOUT (d̂ = 0).
      The fallback ends with the first estimate that pairs again.
    * While the observer is not active (:meth:`observer_lifecycle`) the fallback
      starts at once: HELD while the newest estimate is at most ``estimate_hold`` periods
      old, then WITHOUT; in lockstep the state waits.

    A state that comes while an older one waits replaces it (realtime acts on the freshest
    inputs); the one replaced is counted ``dropped``.  Only estimates stamped at or after
    the last sample answered are kept.  Times are in stamps (ns) and periods of
    ``clock``: no wall clock here.

    Parameters
    ----------
    clock : SampleClock
        The controller's clock: the last sample answered, the period, the mode.
    count : callable, optional
        ``count(name)``, handed each count (the node's diagnostics); by default it does
        nothing.

    Attributes
    ----------
    fallback : str or None
        None, HELD or WITHOUT.
    newest : tuple or None
        (stamp, Estimate or None) of the newest estimate; None while the observer is unseen.
    dropped : int
        States replaced, in all.
    mismatched : int
        Estimates completed here that were not the observer's own: its inputs differed: a
        lost or late command, a state it did not answer, a change in flight.
    """

    def __init__(self, clock, count=lambda name: None):
        self.clock = clock
        self.count = count
        self.estimate_timeout = self.estimate_hold = 0.0   # periods; set by the node
        self.limit = float('inf')
        self.use_observer = True     # False: every state is answered at once, d̂ = 0
        self.completable = False     # the observer's parameters are known
        self.observer_active = True  # its lifecycle: an inactive one estimates nothing
        self.estimates = {}          # stamp -> Estimate, only stamps >= the last answered
        self.newest = None           # (stamp, Estimate or None) of the newest; None: unseen
        self.reset()
        self.dropped = self.mismatched = 0

    def configure(self, values):
        """The controller's parameters the rules follow; called again on each accepted change.

        Parameters
        ----------
        values : mapping
            The controller's parameters; estimate_timeout, estimate_hold, input_limit (the
            ``limit``) and use_observer are read.
        """
        self.estimate_timeout, self.estimate_hold = (values['estimate_timeout'],
                                                     values['estimate_hold'])
        self.limit, self.use_observer = values['input_limit'], values['use_observer']

    def reset(self, floor_ns=None, keep=None):
        """A new run: forget the old one's states and estimates.

        Parameters
        ----------
        floor_ns : int or None, optional
            The new run's first stamp (estimates from it on stay); None by default.
        keep : int or None, optional
            Else the stamp of the new run's first state (its estimate, if it came first, stays);
            None by default.
        """
        self.pending = None          # (stamp, x) of the newest state not yet answered
        if floor_ns is not None:
            self.estimates = {s: e for s, e in self.estimates.items() if s >= floor_ns}
        else:
            self.estimates = {keep: self.estimates[keep]} if keep in self.estimates else {}
        if self.newest is not None:  # the observer was seen: stay armed, with nothing of
            self.newest = (keep or floor_ns or 0, None)   # this run to hold
        self.in_a_row = 0            # states overtaken in a row while waiting
        self.fallback = None         # None, HELD or WITHOUT
        self.completed = None        # (stamp, (d̂_f, d̂_f')) of the last completed here

    def restart(self):
        """As a pairing made now: nothing kept, the observer not seen yet (its first
        estimate is waited for, as a controller started now does)."""
        self.reset()
        self.newest = None

    def observer_lifecycle(self, active):
        """The observer's lifecycle: an observer that is not active estimates nothing, so the
        fallback starts at once."""
        self.observer_active = active

    def observer_configured(self, ready):
        """Whether the observer's parameters are known (its ``config``): without them the
        controller cannot complete its step."""
        self.completable = ready

    def completed_here(self, stamp_ns, d_hat_f, d_hat_f_dot):
        """The estimate the controller completed for ``stamp_ns``; the observer's own, if it
        comes, is compared with it (``mismatched``)."""
        self.completed = (stamp_ns, (d_hat_f, d_hat_f_dot))

    def restamp(self, old_ns, new_ns):
        """What is kept by the stamp ``old_ns`` is now known by ``new_ns`` (the plant resumed
        its run after a pause: SampleClock.resume).

        Parameters
        ----------
        old_ns, new_ns : int
            The stamps, in nanoseconds.
        """
        if old_ns in self.estimates:
            self.estimates[new_ns] = self.estimates.pop(old_ns)
        if self.newest is not None and self.newest[0] == old_ns:
            self.newest = (new_ns, self.newest[1])
        if self.completed is not None and self.completed[0] == old_ns:
            self.completed = (new_ns, self.completed[1])

    def state(self, stamp_ns, x):
        """A new state; its answer if it can be answered now, else None.

        Parameters
        ----------
        stamp_ns : int
            The state's stamp, in nanoseconds.
        x : tuple of float
            The state (x1, x2, x3).

        Returns
        -------
        Answer or None
            The answer, or None: wait.  A state older than the one waiting is ignored (None).
        """
        if self.pending is not None:
            if stamp_ns < self.pending[0]:
                return None          # overtaken by a newer one already
            self.dropped += 1
            self.count('dropped')
            self.in_a_row += 1       # it waited for its estimate in vain
        self.pending = (stamp_ns, x)
        if len(self.estimates) > 1:
            last = self.clock.last_ns
            oldest = stamp_ns if last is None else last
            for stamp in [s for s in self.estimates if s < oldest]:
                del self.estimates[stamp]
        return self._answer(self.source())

    def estimate(self, stamp_ns, estimate):
        """A valid estimate of the observer's; the waiting state's answer, or None.

        Parameters
        ----------
        stamp_ns : int
            The estimate's stamp, in nanoseconds.
        estimate : Estimate
            The estimate (:func:`~nftsmc_ros.interface.read_estimate`).

        Returns
        -------
        Answer or None
            The answer, or None: wait.
        """
        if self.newest is None or stamp_ns > self.newest[0]:
            self.newest = (stamp_ns, estimate)          # the observer is alive
        completed = self.completed
        if completed is not None and completed[0] == stamp_ns:
            a, b = completed[1]
            if abs(a - estimate.d_hat_f) > 1e-9 * (1.0 + abs(estimate.d_hat_f)) or \
                    abs(b - estimate.d_hat_f_dot) > 1e-9 * (1.0 + abs(estimate.d_hat_f_dot)):
                self.mismatched += 1
                self.count('mismatched')
        last = self.clock.last_ns
        if last is not None and stamp_ns <= last:
            if stamp_ns < last:
                return None          # older than any sample still to answer
            self.in_a_row = 0        # it answered the sample just used: it keeps up within a
        self.estimates[stamp_ns] = estimate    # period, so it is waited for again from the next
        return self._answer(self.source()) if self.pending is not None else None

    def source(self):
        """How the waiting state is answered now (RECEIVED, COMPLETED, HELD, WITHOUT) or None.

        Returns
        -------
        str or None
            The source, or None: wait.
        """
        if not self.use_observer:
            return WITHOUT
        stamp_ns = self.pending[0]
        found = self._observers(stamp_ns) if self.observer_active else None
        if found is not None:
            self.fallback = None
            self.in_a_row = 0
            return found
        clock, newest = self.clock, self.newest
        if clock.lockstep:
            return None
        if newest is None:            # not seen yet: wait for it, unless it is not active
            if self.observer_active:
                return None
            self.fallback = WITHOUT
            return WITHOUT
        age = (stamp_ns - newest[0]) * 1e-9 / clock.period
        hold = self.estimate_hold
        if self.observer_active:
            if age <= self.estimate_timeout and self.in_a_row < self.estimate_timeout:
                return None
            hold += self.estimate_timeout
        # (a negative age is an estimate stamped after this state: not one to hold)
        held = newest[1] is not None and 0 <= age <= hold
        self.fallback = HELD if held else WITHOUT
        return self.fallback

    def _observers(self, stamp_ns):
        estimates = self.estimates
        if stamp_ns in estimates:
            return RECEIVED
        previous = self.clock.last_ns
        before = estimates.get(previous)
        if before is None or not self.completable:
            return None
        limit = self.limit
        if not (math.isfinite(before.z) and math.isfinite(before.d_hat) and
                abs(before.z) <= limit and abs(before.d_hat) <= limit):
            return None
        # the observer estimated a state between that this controller did not answer (it
        # lacks that sample's f, u): its estimate of stamp_ns is on its way
        if len(estimates) > 1 and any(previous < stamp < stamp_ns for stamp in estimates):
            return None
        return COMPLETED

    def _answer(self, source):
        """The waiting state answered from ``source`` (None: it waits)."""
        if source is None:
            return None
        stamp_ns, x = self.pending
        self.pending = None
        if source == RECEIVED:
            estimate = self.estimates[stamp_ns]
        elif source == COMPLETED:
            estimate = self.estimates[self.clock.last_ns]
        else:
            estimate = self.newest[1] if source == HELD else None
        return Answer(stamp_ns, x, estimate, source)


class FallbackNotice:
    """What the controller says of its observer fallback as the samples it answers go by.

    The fallback is None, HELD or WITHOUT.  Each change is counted
    (``count('fallbacks')``, for /diagnostics), and the mode it is in told in one line
    (on ``logger``) at most once a second of stamps: an observer that lags around
    ``estimate_timeout`` flaps in and out.  So the line of a return may come up to a second
    after it: it says since when the estimates are back and how many samples went without.

    Parameters
    ----------
    clock : SampleClock
        The controller's SampleClock (the period, for ages in periods).
    count : callable
        ``count(name)``.
    logger : object
        Its ``info(text)`` and ``warning(text)`` take the lines (the node's rclpy logger).
    """

    def __init__(self, clock, count, logger):
        self.clock, self.count, self.logger = clock, count, logger
        self.seen = None             # the mode as last counted
        self.told = None             # ... and as last logged
        self.told_at = None          # stamp of the last line
        self.back_ns = None          # stamp of the first sample after the last fallback
        self.fallen = 0              # samples answered in a fallback since the last return

    def update(self, pairing, stamp_ns, estimate_hold):
        """After the sample stamped ``stamp_ns`` was answered: count and tell a change.

        Parameters
        ----------
        pairing : EstimatePairing
            Its fallback and newest estimate.
        stamp_ns : int
            The sample's stamp, in nanoseconds.
        estimate_hold : float
            The controller's parameter, for the line.
        """
        mode = pairing.fallback
        if mode is not None:
            self.fallen += 1
        if mode == self.seen and mode == self.told:
            return                   # the common case: every sample, nothing to say
        if mode != self.seen:
            self.seen = mode
            self.count('fallbacks')
            if mode is None:
                self.back_ns = stamp_ns
        if mode == self.told or (self.told_at is not None
                                 and stamp_ns - self.told_at < 1_000_000_000):
            return                   # told already, or within the second: told within it
        self.told, self.told_at = mode, stamp_ns
        newest = pairing.newest
        age = (stamp_ns - newest[0]) * 1e-9 / self.clock.period if newest else float('nan')
        if mode is None:
            fallen, self.fallen = self.fallen, 0
            since = (stamp_ns - self.back_ns) * 1e-9 / self.clock.period
            self.logger.info('estimates are back: the law uses the observer again, since '
                     f'{since:.0f} periods ({fallen} samples answered in the fallback)')
        elif mode == HELD:
            self.logger.warning(f'no estimate for {age:.0f} periods: the observer is silent; '
                     f'holding its last estimate (estimate_hold = {estimate_hold:g} periods)')
        else:
            self.logger.warning(f'no estimate for {age:.0f} periods: running without the '
                     'estimate (d̂ = 0) until it is back')
