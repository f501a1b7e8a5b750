"""What the controller tracks at each sample: the reference of its parameters, the setpoints
taken from the ``reference`` topic, and live changes of either, applied at the next sample
answered, as the offline simulator applies them (nftsmc_core.sim.simulate: a setpoint, then
a parameter change, at the sample's model time).  ROS-free: the node hands it its inputs by
method calls; tested in samples without rclpy (tests/controller/test_tracking.py)."""
from nftsmc_core.functions import bounded
from nftsmc_core.params import component_params
from nftsmc_core.reference import make_reference, reconfigure

__all__ = ['Tracking']


class Tracking:
    """The controller's reference (docs/theory.md §9).

    Parameters
    ----------
    values : mapping
        The controller's validated parameters; the reference's are read.

    Attributes
    ----------
    reference : Sine or SetpointFilter or None
        What the law tracks now; None: regulation to 0.
    setpoint : float or None
        The last setpoint applied (None before the first).
    """

    def __init__(self, values):
        self.values = component_params('reference', values)
        self.setpoint = None
        self._setpoint = None        # taken, not applied yet
        self._changed = False        # the parameters changed, not applied yet
        self.reference = make_reference(self.values)

    def configure(self, values):
        """An accepted parameter change: the reference's part applies from the next sample.

        Parameters
        ----------
        values : mapping
            The controller's parameters after the change.
        """
        new = component_params('reference', values)
        if dict(new) != dict(self.values):
            self.values, self._changed = new, True

    def take(self, level, limit):
        """A setpoint from the topic; it applies from the next sample.  One that is not
        finite or beyond ±``limit`` is refused (False), as every input of the loop.

        Parameters
        ----------
        level : float
            The new setpoint for x1.
        limit : float
            The bound on its magnitude (``input_limit``).

        Returns
        -------
        bool
            True if taken.
        """
        if not bounded(level, limit=limit):
            return False
        self._setpoint = level
        return True

    def restart(self):
        """A new run: the reference starts again at its model time 0, from the offset, with
        the setpoint in force."""
        if self._setpoint is not None:
            self.setpoint, self._setpoint = self._setpoint, None
        self._changed = False
        self.reference = make_reference(self.values, 0.0, self.setpoint)

    def at(self, t):
        """(r, r', r'', r''', r'''') of the sample at model time ``t``, or None (regulation);
        a setpoint or change taken since the last sample applies from this one.

        Parameters
        ----------
        t : float
            The controller's model time of the sample.

        Returns
        -------
        tuple of float or None
            The reference and its first four derivatives.
        """
        if self._setpoint is not None:
            self.setpoint, self._setpoint = self._setpoint, None
            if self.reference is not None and self.reference.kind == 'topic':
                self.reference.set(t, self.setpoint)
        if self._changed:
            self._changed = False
            self.reference = reconfigure(self.reference, self.values, t, self.setpoint)
        return None if self.reference is None else self.reference.at(t)

    @property
    def level(self):
        """The level r is set to: a step's or setpoint's (the filter's input), a sine's
        offset; None without a reference."""
        reference = self.reference
        if reference is None:
            return None
        return reference.level if reference.kind != 'sine' else reference.offset
