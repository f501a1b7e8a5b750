"""The realtime plant's model between its ticks, with the interval after a command
integrated ahead.  ROS-free: the stepping says when (nftsmc_plant.stepping)."""
import math

from nftsmc_core.sim import rk4_zoh

__all__ = ['AheadMotion']


class AheadMotion:
    """x under the held u (ZOH, RK4), moved to each tick's model time.

    Once a command is applied, the rest of the interval to the next tick (its time
    predicted: this tick's plus one period) is integrated at once with the new u
    (:meth:`integrate_ahead`), so the tick publishes without integrating first: the state
    goes out a step's RK4 sooner.  The same spans and substeps as integrating at the tick:
    the same numbers (bit for bit on the tests' driven clock).  A tick later than
    predicted integrates the difference; a second command, a new run or a parameter change
    drops what was integrated ahead (:meth:`drop`).

    Parameters
    ----------
    model : nftsmc_core.plants.Plant
        The plant's model.
    rate_hz : float
        Ticks a second: a nominal span is one period.
    substeps : int
        RK4 substeps a period (the caller may change it: a live parameter).
    """

    def __init__(self, model, rate_hz, substeps):
        self.model, self.rate_hz, self.substeps = model, rate_hz, substeps
        self.ahead = None             # (model time, x) at the next tick, with the u held now

    def drop(self):
        self.ahead = None

    def steps(self, span):
        """RK4 substeps of a span of model time: ``substeps`` a period, scaled.  A nominal
        span is one period up to the rounding of t = ns / 1e9: the allowance keeps its
        ceiling at ``substeps``, not one more."""
        return max(1, math.ceil(self.substeps * span * self.rate_hz - 1e-6))

    def advance(self, t, x, u, t_to):
        """(t, x) moved with u held to model time ``t_to``, from the state integrated ahead
        to a time up to ``t_to``, if there is one."""
        ahead, self.ahead = self.ahead, None
        if ahead is not None and t < ahead[0] <= t_to:
            t, x = ahead
        span = t_to - t
        if span > 0.0:
            x = rk4_zoh(self.model, t, x, u, span, self.steps(span))
        return t_to if span > 0.0 else t, x

    def integrate_ahead(self, t, x, u, t_next):
        """The state at the predicted next tick ``t_next``, with the u held now."""
        span = t_next - t
        if span > 0.0:
            self.ahead = (t_next, rk4_zoh(self.model, t, x, u, span, self.steps(span)))
