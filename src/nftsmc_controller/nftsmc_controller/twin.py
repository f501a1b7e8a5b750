"""The observer's step as the controller completes it when the observer's estimate of a
state has not come (docs/theory.md §6).  ROS-free: the node hands it the observer's
``config`` and the samples; tested without rclpy."""
from nftsmc_core import params as schema
from nftsmc_core.observer import TSMObserver
from nftsmc_ros import documents

__all__ = ['ObserverTwin']


class ObserverTwin:
    """A :class:`~nftsmc_core.observer.TSMObserver` on the observer node's parameters, as
    that node last published them on ``config``.

    From the observer's estimate of the last sample answered (its z, d̂_f and raw d̂), the
    controller's own f, b and u of that sample and x_k, :meth:`complete` is, to the last
    bit, the estimate the observer makes of sample k with the same parameters and interval
    (the same code: Eqs. 13-15).  There is no twin (:attr:`ready` False) until a valid
    config of the observer came, nor while the observer runs another model: the
    controller then waits for the observer's own estimate of each sample.

    Parameters
    ----------
    plant : nftsmc_core.plants.Plant
        The controller's model (f and b of each sample).
    model : str
        Its name, the ``model`` parameter the observer's config must carry.
    """

    def __init__(self, plant, model):
        self.plant, self.model = plant, model
        self.observer = None

    @property
    def ready(self):
        return self.observer is not None

    def read_config(self, text):
        """A ``config`` document: the observer's configures the twin, another node's
        changes nothing.  Returns a line to log if the twin is off because of it (None
        otherwise)."""
        try:
            node, values, _ = documents.read_config(text)
        except ValueError as exc:
            return self.forget(exc)
        return self.configure(values) if node == 'observer' else None

    def forget(self, reason):
        """A config that cannot be read (an observer of another version, say): no twin,
        the observer's estimates are waited for.  Returns the line to log."""
        self.observer = None
        return f'ignoring a config message: {reason}'

    def configure(self, values):
        """The observer's parameter ``values`` from its config.  Returns a line to log if
        the twin is off because of them (None otherwise)."""
        try:
            values = schema.validate(values, node='observer')
        except ValueError as exc:
            return self.forget(exc)
        if values['model'] != self.model:
            self.observer = None
            return (f"the observer runs model {values['model']!r}: waiting for its estimate "
                    'of each sample')
        if self.observer is None:
            self.observer = TSMObserver(self.plant, values)
        else:
            self.observer.params = values.part('observer')
        return None

    def complete(self, previous, f, b, u, t, x, dt):
        """(d̂_f, d̂_f') of sample k at model time ``t``, state ``x``, ``dt`` after sample
        k-1, from the observer's estimate ``previous`` of sample k-1 (z, d̂_f, d̂) and f, b,
        u of that sample."""
        self.observer.resume(previous.z, previous.d_hat_f, previous.d_hat, f, b, u)
        completed = self.observer.estimate(t, x, dt)
        return float(completed.d_hat_f), float(completed.d_hat_f_dot)
