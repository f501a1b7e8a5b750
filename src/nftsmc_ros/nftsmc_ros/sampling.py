"""Model time and sample interval of each state sample, recovered from its stamp.

Observer and controller see the plant only through stamped state samples.
:class:`SampleClock` turns a stamp into (t, dt) for the core objects:

* lockstep: the stamp is sample k of the plant's sim time, k = stamp · rate;
  t = k Ts and dt = Ts exactly, as in the offline simulator;
* realtime: t is the time since the run's first stamp and dt the measured
  interval since the previous sample used (not the nominal Ts), at most
  ``max_interval`` nominal periods: integrating one sample's rate over a long
  stall would kick the loop (measured here: a 43 ms stall of the plant process
  turned into a 23-unit jump of u), while the samples of the gap are lost anyway.

It also classifies a stamp: new; a repeat of the last one (the plant re-sent
a sample); a restart (a new plant run: reset the state; in lockstep sample 0
again, in realtime a stamp more than ``restart_after`` seconds after the last
one used: a restarted plant or an outage); or stale (any other stamp not newer
than the last one used: a foreign or delayed message, ignored).
"""

from . import interface as io

__all__ = ['SampleClock', 'admit_state', 'NEW', 'REPEAT', 'RESTART', 'STALE']

NEW, REPEAT, RESTART, STALE = 'new', 'repeat', 'restart', 'stale'


def admit_state(node, clock, msg):
    """The gate of a state sample into the observer or the controller.

    Returns (stamp, x, kind) with kind NEW, REPEAT or RESTART, or None for a sample
    with non-finite values, a foreign frame or a stale stamp (logged, throttled).
    """
    x = io.read_state(msg)
    if x is None or msg.header.frame_id != io.FRAME_ID:
        node.get_logger().warning('ignoring a state sample with non-finite values or frame '
                                  f'{msg.header.frame_id!r}', throttle_duration_sec=1.0)
        return None
    ns = io.stamp_ns(msg)
    kind = clock.classify(ns)
    if kind == STALE:
        node.get_logger().warning('ignoring a state sample older than the last one used',
                                  throttle_duration_sec=1.0)
        return None
    return ns, x, kind


class SampleClock:
    def __init__(self, mode, rate_hz, max_interval=3.0, restart_after=0.5):
        self.lockstep = mode == 'lockstep'
        self.rate_hz = rate_hz
        self.period = 1.0 / rate_hz
        self.max_interval = max_interval     # in nominal periods; may be changed live
        self.restart_after = restart_after   # s (realtime); may be changed live
        self.reset()

    def reset(self):
        """Forget the run: the next stamp is a first sample."""
        self.last_ns = None
        self.origin_ns = None

    def classify(self, ns):
        """NEW, REPEAT (the last stamp used), RESTART (lockstep sample 0; realtime a gap
        over ``restart_after``) or STALE."""
        if self.last_ns is None:
            return NEW
        if ns > self.last_ns:
            gap = (ns - self.last_ns) / 1e9
            return RESTART if not self.lockstep and gap > self.restart_after else NEW
        if ns == self.last_ns:
            return REPEAT
        return RESTART if self.lockstep and ns == 0 else STALE

    def restart_reason(self):
        """Why a RESTART sample starts a new run, for the log."""
        if self.lockstep:
            return 'lockstep sample 0 again'
        return f'no state sample for more than restart_after = {self.restart_after:g} s'

    def advance(self, ns):
        """(t, dt) of the sample stamped ``ns``; it becomes the last sample used."""
        if self.lockstep:
            t, dt = round(ns * self.rate_hz / 1e9) * self.period, self.period
        else:
            if self.origin_ns is None:
                self.origin_ns = ns
            t = (ns - self.origin_ns) / 1e9
            dt = self.period if self.last_ns is None else min(
                (ns - self.last_ns) / 1e9, self.max_interval * self.period)
        self.last_ns = ns
        return t, dt
