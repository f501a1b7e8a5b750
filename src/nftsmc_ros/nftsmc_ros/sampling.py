"""Model time and sample interval of each state sample, recovered from its stamp.  ROS-free:
the nodes hand it stamps (nftsmc_ros.sampled_node); tested in samples without rclpy.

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

from nftsmc_core.params import defaults

__all__ = ['SampleClock', 'NEW', 'REPEAT', 'RESTART', 'STALE']

NEW, REPEAT, RESTART, STALE = 'new', 'repeat', 'restart', 'stale'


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
