"""The plant's run: its state x at model time t under the held u, and where the run is.
ROS-free: the steppings drive it and the node publishes the events it returns
(nftsmc_plant.stepping, nftsmc_plant.plant_node); tested in samples without rclpy
(tests/plant/test_run.py)."""
import uuid

from nftsmc_core.sim import rk4_zoh
from nftsmc_ros.documents import RESUMED, RUN_STARTS

__all__ = ['PlantRun', 'WAITING', 'RUNNING', 'PAUSED', 'ENDED']

WAITING, RUNNING, PAUSED, ENDED = 'waiting', 'running', 'paused', 'ended'


class PlantRun:
    """One run of the plant's model, from ``x0``: x at model time t, u held (ZOH).

    The run is WAITING until its first sample, RUNNING, PAUSED (realtime: the node was
    deactivated; it resumes one period after its last sample, in model time) or ENDED.
    Realtime model time is the plant's ROS time since the run's first sample
    (:meth:`clock_in`); lockstep moves t itself (:meth:`integrate`).  Methods that change
    the phase return the ``plant_status`` to publish, (state, fields), or None.

    Parameters
    ----------
    model : nftsmc_core.plants.Plant
        The plant's model.
    x0 : sequence of float
        The initial state.
    period_ns : int
        The sample period, in ns (realtime: a resumed run goes on one period after its
        last sample).
    """

    def __init__(self, model, x0, period_ns):
        self.model, self.period_ns = model, period_ns
        self.restart(x0)

    def restart(self, x0):
        """A new run from ``x0``, under a new id: t and u back to 0, nothing published."""
        self.x = tuple(float(v) for v in x0)
        self.t = 0.0
        self.u = 0.0
        self.id = uuid.uuid4().hex[:12]
        self.phase = WAITING
        self.start_ns = None          # realtime: the ROS time of t = 0
        self.last_stamp = None        # of the last sample published
        self.published = 0            # distinct samples (a lockstep re-send is not one)

    # --- realtime: model time from the plant's clock -----------------------------------
    def clock_in(self, now_ns):
        """Clock in at ``now_ns``: (t then, the status to publish or None).  The run's first
        instant starts it (``run starts``, stamped ``now_ns``); the first after a pause
        resumes it one period after its last sample (``resumed``), so observer and
        controller move their clocks by as much (SampleClock.resume)."""
        event = None
        if self.start_ns is None:
            self.start_ns = now_ns
            self.phase = RUNNING
            event = ('running', dict(reason=RUN_STARTS, first_stamp=now_ns))
        elif self.phase == PAUSED:
            self.phase = RUNNING
            self.start_ns = now_ns - (self.last_stamp - self.start_ns) - self.period_ns
            event = ('running', dict(reason=RESUMED, first_stamp=now_ns,
                                     t=(now_ns - self.start_ns) / 1e9))
        return (now_ns - self.start_ns) / 1e9, event

    def time_of(self, stamp_ns):
        """Realtime model time of the ROS time ``stamp_ns``."""
        return (stamp_ns - self.start_ns) / 1e9

    def pause(self):
        """Deactivated mid-run: no sample until resumed; the ``paused`` status, or None if
        no sample went out yet or the run ended."""
        if self.last_stamp is None or self.phase == ENDED:
            return None
        self.phase = PAUSED
        return ('paused', dict(t=self.time_of(self.last_stamp), last_stamp=self.last_stamp))

    @property
    def running(self):
        """A sample went out and the run is neither paused nor ended (commands apply)."""
        return self.start_ns is not None and self.phase == RUNNING

    # --- the state ------------------------------------------------------------------------
    def hold(self, u, limit=float('inf')):
        """Hold ``u`` from now on, clipped to the actuator's range ±``limit``."""
        self.u = min(max(u, -limit), limit)

    def move(self, t, x):
        """The state ``x`` at model time ``t``, integrated elsewhere (AheadMotion)."""
        self.t, self.x = t, x

    def integrate(self, span, substeps, t):
        """Move x over ``span`` s with u held (RK4, ``substeps``) to model time ``t``."""
        self.x = rk4_zoh(self.model, self.t, self.x, self.u, span, substeps)
        self.t = t

    def published_sample(self, stamp_ns):
        """Sample ``stamp_ns`` went out (again, for a lockstep re-send)."""
        if stamp_ns != self.last_stamp:
            self.published += 1
        self.last_stamp = stamp_ns

    def end(self, **fields):
        """The run is done: the ``ended`` status, with the samples it published."""
        self.phase = ENDED
        return ('ended', dict(samples=self.published, **fields))
