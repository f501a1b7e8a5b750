"""Model time and sample interval of each state sample, recovered from its stamp.

Observer and controller see the plant only through stamped state samples.
:class:`SampleClock` turns a stamp into (t, dt) for the core objects:

* lockstep: the stamp is sample k of the plant's sim time, k = stamp · rate;
  t = (k - k0) Ts, k0 the run's first sample, and dt = Ts exactly, as in the offline
  simulator;
* realtime: t is the time since the run's first stamp and dt the measured
  interval since the previous sample used (not the nominal Ts), at most
  ``max_interval`` nominal periods: integrating one sample's rate over a long
  stall would kick the loop (tests/ros/test_stall.py), while the samples of the gap
  are lost anyway.

It also classifies a stamp: new; a repeat of the last one (the plant re-sent
a sample); a restart (a new plant run: reset the state; in lockstep a skipped sample,
which is how the plant starts a new run, or sample 0 again, a restarted plant; in
realtime a stamp more than ``restart_after`` seconds after the last one used: a
restarted plant or an outage); or stale (any other stamp not newer
than the last one used: a foreign or delayed message, ignored).  A realtime plant also
says when a run starts (``plant_status``, reason ``run starts``, with its id and first
stamp), which tells a restart that no gap shows (faster than ``restart_after``, or with an
earlier clock): see ``SampledNode._run_starts``.

:meth:`SampleClock.late` tells a sample that arrives too late to act on: its transit
(arrival minus stamp) exceeds the shortest transit of the run by more than ``max_age``
periods — e.g. the burst a reliable link re-sends after an outage.  Only the difference
of transits counts, so the plant's and the receiver's clocks need not agree (two hosts
without a common clock); a transit that stays longer for ``restart_after`` seconds of
arrivals (a plant restarted on a host whose clock differs) becomes the new shortest.
"""

import math

from nftsmc_core.params import defaults

from . import interface

__all__ = ['SampleClock', 'EstimatePairing', 'FallbackNotice', 'admit_state', 'decoded',
           'NEW', 'REPEAT', 'RESTART',
           'STALE', 'RECEIVED', 'COMPLETED', 'HELD', 'WITHOUT']

NEW, REPEAT, RESTART, STALE = 'new', 'repeat', 'restart', 'stale'


def decoded(node, data, decode=interface.decode):
    """``decode(data)`` of a raw message, or None if it is garbled.

    A garbled message is counted ``garbled`` in the node's stats (what it is is not logged
    here: this runs per message).

    Parameters
    ----------
    node : SampledNode
        The node (its ``stats``).
    data : bytes
        The raw message.
    decode : callable, optional
        ``decode(data)``, raising ValueError for a garbled message;
        :func:`~nftsmc_ros.interface.decode` by default.

    Returns
    -------
    object or None
        What ``decode`` returned, or None.
    """
    try:
        return decode(data)
    except ValueError:
        node.stats.count('garbled')
        return None


def admit_state(node, clock, data):
    """The gate of a state sample into the observer or the controller.

    Parameters
    ----------
    node : SampledNode
        The node: its ``input_limit`` parameter and its ``stats``.
    clock : SampleClock
        The node's clock, which classifies the stamp.
    data : bytes
        The serialized state, a raw subscription's bytes.

    Returns
    -------
    tuple or None
        (stamp, x, kind) with kind NEW, REPEAT or RESTART, or None for a message that
        is not a state (counted ``garbled``), has non-finite values or values beyond
        ±``input_limit`` or a foreign frame (``refused``), or a stale stamp (``stale``).
    """
    message = decoded(node, data)
    if message is None:
        return None
    stamp_ns, frame_id, values = message
    x = interface.read_state(values, node.params.values['input_limit'])
    if x is None or frame_id != interface.FRAME_ID:
        node.stats.count('refused')
        return None
    kind = clock.classify(stamp_ns)
    if kind == STALE:
        node.stats.count('stale')
        return None
    return stamp_ns, x, kind


_DEFAULTS = defaults()


class SampleClock:
    """Model time, interval and kind of each state sample of one node, from its stamp.

    Parameters
    ----------
    mode : {'realtime', 'lockstep'}
        The plant's mode.
    rate_hz : float
        The plant's sample rate.
    max_interval, restart_after : float, optional
        The node's parameters of these names; the schema's defaults if not given.
    max_age : float, optional
        The controller's ``max_state_age`` (periods); 0, the default: no sample is late.

    Attributes
    ----------
    max_interval : float
        In nominal periods; may be changed live.
    restart_after : float
        In seconds (realtime); may be changed live.
    max_age : float
        In periods (realtime; 0: no sample is late); may be changed live.
    """

    def __init__(self, mode, rate_hz, max_interval=_DEFAULTS['max_interval'],
                 restart_after=_DEFAULTS['restart_after'], max_age=0.0):
        self.lockstep = mode == 'lockstep'
        self.rate_hz = rate_hz
        self.period = 1.0 / rate_hz
        self.max_interval = max_interval     # in nominal periods; may be changed live
        self.restart_after = restart_after   # s (realtime); may be changed live
        self.max_age = max_age               # periods (realtime; 0: no sample is late)
        self.shortest_transit = None        # ns, arrival minus stamp
        self.late_since = None              # arrival of the first of a row of late samples
        self.reset()

    def reset(self, floor_ns=None):
        """Forget the run: the next stamp is a first sample.

        Parameters
        ----------
        floor_ns : int or None, optional
            The first stamp of a new run the plant announced; older stamps are the
            old run's, still in flight (refused, unless restart_after's worth of samples in a
            row is refused: then the announcement was wrong, and the floor goes).  It may be
            another plant on another clock, so the quickest transit is forgotten too; after a
            gap in the same plant's stamps (None, the default) it is kept (what a reliable link
            re-sends after an outage must still count as late).
        """
        self.last_ns = None
        self.seen_ns = None               # lockstep: the newest stamp classified NEW
        self.origin_ns = None
        self.floor_ns = floor_ns
        self.below_floor = 0
        if floor_ns is not None:
            self.shortest_transit = None
            self.late_since = None

    def late(self, stamp_ns, arrived_ns):
        """True if the sample came more than ``max_age`` periods later than the run's quickest.

        Only the difference of transits (arrival minus stamp) counts.  A transit that stays
        longer for ``restart_after`` seconds of arrivals becomes the new shortest.  Never late
        in lockstep or with ``max_age`` 0.

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp, in nanoseconds.
        arrived_ns : int
            Its arrival, in nanoseconds of the receiver's clock.

        Returns
        -------
        bool
            True if it is too late to act on.
        """
        transit = arrived_ns - stamp_ns
        if self.shortest_transit is None or transit < self.shortest_transit:
            self.shortest_transit = transit
        if self.lockstep or not self.max_age or \
                transit - self.shortest_transit <= self.max_age * self.period * 1e9:
            self.late_since = None
            return False
        if self.late_since is None:
            self.late_since = arrived_ns
        elif (arrived_ns - self.late_since) / 1e9 > self.restart_after:
            self.shortest_transit = transit  # no outage lasts this long: the clocks moved
            self.late_since = None
            return False
        return True

    def classify(self, stamp_ns):
        """NEW, REPEAT (the last stamp used), RESTART or STALE.

        RESTART: in lockstep a skipped sample or sample 0; in realtime a gap over
        ``restart_after``.  A stamp below the floor of :meth:`reset` is STALE, until
        restart_after's worth of them came (then the floor goes).

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp, in nanoseconds.

        Returns
        -------
        str
            NEW, REPEAT, RESTART or STALE.
        """
        if self.floor_ns is not None and stamp_ns < self.floor_ns:
            self.below_floor += 1
            if self.below_floor <= self.restart_after * self.rate_hz:
                return STALE
            self.floor_ns = None
        if self.last_ns is None:
            return NEW
        if stamp_ns > self.last_ns:
            if self.lockstep:
                # the newest stamp seen, not the last used: an observer that waits for a
                # command may be handed the next sample before it used this one
                newest = max(self.last_ns, self.seen_ns or 0)
                if stamp_ns - newest > 1.5 * self.period * 1e9:
                    return RESTART
                self.seen_ns = max(newest, stamp_ns)
                return NEW
            gap = (stamp_ns - self.last_ns) / 1e9
            return RESTART if gap > self.restart_after else NEW
        if stamp_ns == self.last_ns:
            return REPEAT
        return RESTART if self.lockstep and stamp_ns == 0 else STALE

    def restart_reason(self):
        """Why a RESTART sample starts a new run, for the log.

        Returns
        -------
        str
            The reason, for the clock's mode.
        """
        if self.lockstep:
            return 'lockstep: a skipped sample or sample 0 again'
        return f'no state sample for more than restart_after = {self.restart_after:g} s'

    def resume(self, first_ns):
        """The plant resumes its run, after a pause, with the sample stamped ``first_ns``.

        The stamps jump by the pause; model time and intervals do not: that sample comes one
        nominal period after the last one used, and no gap starts a new run.

        Parameters
        ----------
        first_ns : int
            The stamp of the first sample after the pause.

        Returns
        -------
        tuple or None
            (old, new) stamp the last sample used is known by now, or None if there was none
            before ``first_ns`` (nothing moves).
        """
        if self.lockstep or self.last_ns is None or first_ns <= self.last_ns:
            return None
        old, new = self.last_ns, first_ns - round(1e9 / self.rate_hz)
        self.origin_ns += new - old
        self.last_ns = new
        return old, new

    def advance(self, stamp_ns):
        """(t, dt) of the sample stamped ``stamp_ns``; it becomes the last sample used.

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp, in nanoseconds.

        Returns
        -------
        t : float
            The model time: in lockstep (k - k0) Ts, k0 the run's first sample; in realtime the
            time since the run's first stamp.
        dt : float
            In lockstep Ts; in realtime the interval since the last sample used, at most
            ``max_interval`` nominal periods (Ts at the first sample of a run).
        """
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        if self.lockstep:
            k = round((stamp_ns - self.origin_ns) * self.rate_hz / 1e9)
            t, dt = k * self.period, self.period
        else:
            t = (stamp_ns - self.origin_ns) / 1e9
            dt = self.period if self.last_ns is None else min(
                (stamp_ns - self.last_ns) / 1e9, self.max_interval * self.period)
        self.last_ns = stamp_ns
        return t, dt


# --- the controller's pairing of states with the observer's estimates -----------------------
RECEIVED, COMPLETED, HELD, WITHOUT = 'received', 'completed', 'held', 'none'


class EstimatePairing:
    """Which estimate the controller's law runs on for each state sample, or wait.

    Fed the controller's inputs in the order they arrive (:meth:`state`, :meth:`estimate`),
    it returns, each time a state can be answered, its source; otherwise None (wait).  The
    rules, for the newest state not yet answered (stamp ``stamp_ns``):

    * RECEIVED: the observer's estimate of ``stamp_ns`` came.
    * COMPLETED: the observer's estimate of the last sample answered came, its z and d̂ are
      finite within ±``limit``, the observer's parameters are known (``completable``) and
      it estimated no state between that this controller did not answer: the controller
      completes the observer's step for ``stamp_ns`` itself (docs/theory.md §6).
    * WITHOUT at once if ``use_observer`` is off;
    * otherwise wait, in lockstep always; in realtime until the newest estimate is more than
      ``estimate_timeout`` periods older than the state, or ``estimate_timeout`` states in
      a row went unanswered (the observer lags): then HELD, the newest estimate, while it
      is at most ``estimate_timeout + estimate_hold`` periods old, else WITHOUT (d̂ = 0).
      The fallback ends with the first estimate that pairs again.
    * While the observer is not active (``observer_active`` false: its lifecycle) the fallback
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
    completable : bool
        The observer's parameters are known.
    observer_active : bool
        The observer is active, as far as its lifecycle is known (True until told).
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
        """A new state; its source if it can be answered now, else None.

        Parameters
        ----------
        stamp_ns : int
            The state's stamp, in nanoseconds.
        x : tuple of float
            The state (x1, x2, x3).

        Returns
        -------
        str or None
            RECEIVED, COMPLETED, HELD or WITHOUT (:meth:`source`), or None: wait.  A state older
            than the one waiting is ignored (None).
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
        return self.source()

    def estimate(self, stamp_ns, estimate):
        """A valid estimate of the observer's; the waiting state's source, or None.

        The source if the waiting state can be answered now, else None.

        Parameters
        ----------
        stamp_ns : int
            The estimate's stamp, in nanoseconds.
        estimate : Estimate
            The estimate (:func:`~nftsmc_ros.interface.read_estimate`).

        Returns
        -------
        str or None
            RECEIVED, COMPLETED, HELD or WITHOUT (:meth:`source`), or None: wait.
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
        return self.source() if self.pending is not None else None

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

    def take(self, source):
        """(stamp, x, estimate) of the waiting state, answered now from ``source``.

        Parameters
        ----------
        source : str
            RECEIVED, COMPLETED, HELD or WITHOUT.

        Returns
        -------
        stamp_ns : int
            The state's stamp.
        x : tuple of float
            The state.
        estimate : Estimate or None
            Its own (RECEIVED), the last answered sample's, to complete from (COMPLETED), the
            newest (HELD), or None (WITHOUT).
        """
        stamp_ns, x = self.pending
        self.pending = None
        if source == RECEIVED:
            return stamp_ns, x, self.estimates[stamp_ns]
        if source == COMPLETED:
            return stamp_ns, x, self.estimates[self.clock.last_ns]
        return stamp_ns, x, self.newest[1] if source == HELD else None


class FallbackNotice:
    """What the controller says of its observer fallback as the samples it answers go by.

    The fallback is None, HELD or WITHOUT.  Each change is counted
    (``count('fallbacks')``, for /diagnostics), and the mode it is in told in one line
    (``log(level, text)``) at most once a second of stamps: an observer that lags around
    ``estimate_timeout`` flaps in and out.  So the line of a return may come up to a second
    after it: it says since when the estimates are back and how many samples went without.

    Parameters
    ----------
    clock : SampleClock
        The controller's SampleClock (the period, for ages in periods).
    count : callable
        ``count(name)``.
    log : callable
        ``log(level, text)``, level 'info' or 'warning'.
    """

    def __init__(self, clock, count, log):
        self.clock, self.count, self.log = clock, count, log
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
            self.log('info', 'estimates are back: the law uses the observer again, since '
                     f'{since:.0f} periods ({fallen} samples answered in the fallback)')
        elif mode == HELD:
            self.log('warning', f'no estimate for {age:.0f} periods: the observer is silent; '
                     f'holding its last estimate (estimate_hold = {estimate_hold:g} periods)')
        else:
            self.log('warning', f'no estimate for {age:.0f} periods: running without the '
                     'estimate (d̂ = 0) until it is back')
