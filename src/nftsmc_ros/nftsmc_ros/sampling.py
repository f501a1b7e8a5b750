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

from . import interface as io

__all__ = ['SampleClock', 'admit_state', 'decoded', 'NEW', 'REPEAT', 'RESTART', 'STALE']

NEW, REPEAT, RESTART, STALE = 'new', 'repeat', 'restart', 'stale'


def decoded(node, data, what, decode=io.decode):
    """``decode(data)`` of a raw message, or None, logged (throttled), if it is garbled."""
    try:
        return decode(data)
    except ValueError as exc:
        node.get_logger().warning(f'ignoring a garbled {what}: {exc}',
                                  throttle_duration_sec=1.0)
        return None


def admit_state(node, clock, data):
    """The gate of a state sample (serialized, a raw subscription's bytes) into the observer
    or the controller.

    Returns (stamp, x, kind) with kind NEW, REPEAT or RESTART, or None for a message that
    is not a state, has non-finite values or values beyond ±``input_limit``, a foreign
    frame or a stale stamp (logged, throttled).
    """
    message = decoded(node, data, 'state message')
    if message is None:
        return None
    ns, frame_id, values = message
    x = io.read_state(values, node.params.values['input_limit'])
    if x is None or frame_id != io.FRAME_ID:
        node.get_logger().warning(f'ignoring a state message of {len(values)} values, '
                                  'non-finite values (or beyond ±input_limit) or frame '
                                  f'{frame_id!r}', throttle_duration_sec=1.0)
        return None
    kind = clock.classify(ns)
    if kind == STALE:
        node.get_logger().warning('ignoring a state sample older than the last one used',
                                  throttle_duration_sec=1.0)
        return None
    return ns, x, kind


class SampleClock:
    def __init__(self, mode, rate_hz, max_interval=3.0, restart_after=0.5, max_age=0.0):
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

        ``floor_ns``: the first stamp of a new run the plant announced; older stamps are the
        old run's, still in flight (refused, unless restart_after's worth of samples in a
        row is refused: then the announcement was wrong, and the floor goes).  It may be
        another plant on another clock, so the quickest transit is forgotten too; after a
        gap in the same plant's stamps it is kept (what a reliable link re-sends after an
        outage must still count as late).
        """
        self.last_ns = None
        self.seen_ns = None               # lockstep: the newest stamp classified NEW
        self.origin_ns = None
        self.floor_ns = floor_ns
        self.below_floor = 0
        if floor_ns is not None:
            self.shortest_transit = None
            self.late_since = None

    def late(self, ns, arrived_ns):
        """True if the sample stamped ``ns`` that arrived at ``arrived_ns`` (the receiver's
        clock) came more than ``max_age`` periods later than the quickest of the run."""
        transit = arrived_ns - ns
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

    def classify(self, ns):
        """NEW, REPEAT (the last stamp used), RESTART (lockstep a skipped sample or sample 0;
        realtime a gap over ``restart_after``) or STALE."""
        if self.floor_ns is not None and ns < self.floor_ns:
            self.below_floor += 1
            if self.below_floor <= self.restart_after * self.rate_hz:
                return STALE
            self.floor_ns = None
        if self.last_ns is None:
            return NEW
        if ns > self.last_ns:
            if self.lockstep:
                # the newest stamp seen, not the last used: an observer that waits for a
                # command may be handed the next sample before it used this one
                newest = max(self.last_ns, self.seen_ns or 0)
                if ns - newest > 1.5 * self.period * 1e9:
                    return RESTART
                self.seen_ns = max(newest, ns)
                return NEW
            gap = (ns - self.last_ns) / 1e9
            return RESTART if gap > self.restart_after else NEW
        if ns == self.last_ns:
            return REPEAT
        return RESTART if self.lockstep and ns == 0 else STALE

    def restart_reason(self):
        """Why a RESTART sample starts a new run, for the log."""
        if self.lockstep:
            return 'lockstep: a skipped sample or sample 0 again'
        return f'no state sample for more than restart_after = {self.restart_after:g} s'

    def advance(self, ns):
        """(t, dt) of the sample stamped ``ns``; it becomes the last sample used."""
        if self.origin_ns is None:
            self.origin_ns = ns
        if self.lockstep:
            t, dt = round((ns - self.origin_ns) * self.rate_hz / 1e9) * self.period, self.period
        else:
            t = (ns - self.origin_ns) / 1e9
            dt = self.period if self.last_ns is None else min(
                (ns - self.last_ns) / 1e9, self.max_interval * self.period)
        self.last_ns = ns
        return t, dt
