"""References r(t) the loop tracks, with their first four derivatives (docs/theory.md §9).

The laws act on the error e = (x1 - r, x2 - r', x3 - r''); they are written for u̇, so their
feed-forward is r'''' and every reference here has four bounded derivatives: a sine as it
is, a step or a setpoint through a critically damped fourth-order filter.  Each reference
is a value of the controller's model time t only (no wall clock), evaluated by
:meth:`at`; a setpoint is an event at a time (:meth:`SetpointFilter.set`).
"""
import math

__all__ = ['REFERENCES', 'Reference', 'Sine', 'SetpointFilter', 'make_reference',
           'reconfigure']

#: The ``reference`` parameter's choices.
REFERENCES = ('none', 'step', 'sine', 'topic')


class Reference:
    """A reference r(t); ``kind`` is the ``reference`` parameter it was made for."""

    kind = ''

    def at(self, t):
        """(r, r', r'', r''', r'''') at ``t``.

        Parameters
        ----------
        t : float
            The controller's model time (not before a setpoint already set).

        Returns
        -------
        tuple of float
            r and its first four derivatives.
        """
        return self._at(t)

    def _at(self, t):
        raise NotImplementedError


class Sine(Reference):
    """r = offset + A sin(2π f t).

    Parameters
    ----------
    amplitude, frequency, offset : float
        A, f (Hz) and the offset.
    """

    kind = 'sine'

    def __init__(self, amplitude, frequency, offset):
        self.amplitude, self.frequency, self.offset = amplitude, frequency, offset

    def _at(self, t):
        w = 2.0 * math.pi * self.frequency
        s, c = self.amplitude * math.sin(w * t), self.amplitude * math.cos(w * t)
        return (self.offset + s, w * c, -w * w * s, -w ** 3 * c, w ** 4 * s)


class SetpointFilter(Reference):
    """A setpoint through the critically damped fourth-order filter a⁴/(s + a)⁴, a = 1/τ.

    Four first-order lags in a chain, z1' = a (L - z1), z_i' = a (z_(i-1) - z_i), r = z4;
    between two setpoints the response is closed-form (exp of a times a nilpotent shift), so
    r is exact at any t and r'''' is bounded: a setpoint steps the filter's input L, and
    r'''' steps by a⁴ ΔL while r, r', r'', r''' (and so u) stay continuous.

    Parameters
    ----------
    time_constant : float
        τ > 0, seconds.
    level : float
        The filter at rest at this level from ``t``.
    t : float, optional
        The time it is at rest from; 0.0 by default.
    kind : {'step', 'topic'}, optional
        What sets it: the ``reference`` parameter it was made for; 'topic' by default.
    """

    def __init__(self, time_constant, level, t=0.0, kind='topic'):
        self.kind = kind
        self.rate = 1.0 / time_constant
        self.level = level               # the input L
        self.since = t                   # the start of the present segment
        self.deviation = (0.0,) * 4      # z - L at ``since``

    def _state(self, t):
        """z - L at ``t`` >= since: exp(A (t - since)) applied to the deviation."""
        at = self.rate * (t - self.since)
        decay = math.exp(-at)
        powers = (1.0, at, at * at / 2.0, at ** 3 / 6.0)          # (aτ)^k / k!
        w = self.deviation
        return tuple(decay * sum(powers[k] * w[i - k] for k in range(i + 1)) for i in range(4))

    def _at(self, t):
        w = self._state(t)
        out = [self.level + w[3]]
        for _ in range(4):       # z' = A (z - L): one lag's rate each, the shift below it
            w = tuple(self.rate * ((w[i - 1] if i else 0.0) - w[i]) for i in range(4))
            out.append(w[3])
        return tuple(out)

    def set(self, t, level):
        """The filter's input steps to ``level`` at ``t``.

        Parameters
        ----------
        t : float
            The time of the step, not before the last one.
        level : float
            The new setpoint.
        """
        z = tuple(self.level + w for w in self._state(t))
        self.since, self.level = t, level
        self.deviation = tuple(v - level for v in z)

    def retime(self, t, time_constant):
        """A new time constant from ``t`` on; r and its derivatives below the fourth stay
        as they are at ``t`` (only r'''' steps, as at a setpoint).

        Parameters
        ----------
        t : float
            The time of the change.
        time_constant : float
            The new τ > 0.
        """
        r = self.at(t)
        self.since, self.rate = t, 1.0 / time_constant
        # the deviation z - L whose outputs are r - L, r', r'', r''' at the new rate, read
        # back up the chain from its last lag: row m holds (A^m w)_i for i = 4, 3, ...
        rows = [[r[0] - self.level], [r[1]], [r[2]], [r[3]]]
        for lag in range(3):
            for m in range(3 - lag):
                rows[m].append(rows[m][-1] + rows[m + 1][-1] / self.rate)
        self.deviation = tuple(reversed(rows[0]))


def make_reference(values, t=0.0, setpoint=None):
    """The reference the parameters ``values`` ask for, starting at ``t``; None for 'none'.

    A step starts at rest at ``reference_offset`` and steps by ``reference_amplitude`` at
    ``t``; 'topic' starts at rest at the offset and steps to ``setpoint`` at ``t`` if one
    was given (the last one taken from the topic).

    Parameters
    ----------
    values : mapping
        Validated parameters; the reference's are read (reference, reference_amplitude,
        reference_frequency, reference_offset, reference_time_constant).
    t : float, optional
        The controller's model time it starts at; 0.0 by default.
    setpoint : float or None, optional
        'topic': the setpoint in force; None by default (the offset holds).

    Returns
    -------
    Sine or SetpointFilter or None
        The reference.
    """
    kind, offset = values['reference'], values['reference_offset']
    if kind == 'none':
        return None
    if kind == 'sine':
        return Sine(values['reference_amplitude'], values['reference_frequency'], offset)
    reference = SetpointFilter(values['reference_time_constant'], offset, t, kind)
    level = offset + values['reference_amplitude'] if kind == 'step' else setpoint
    if level is not None:
        reference.set(t, level)
    return reference


def reconfigure(reference, values, t, setpoint=None):
    """The reference after a live change of the reference parameters at ``t``.

    The same filter goes on where it can, so that r stays continuous: a step's new level, a
    new offset before the first setpoint or a new time constant act on the filter as it is
    at ``t``.  A new kind starts anew at
    ``t`` (:func:`make_reference`).

    Parameters
    ----------
    reference : Sine or SetpointFilter or None
        The reference before the change.
    values : mapping
        The parameters after the change; the reference's are read.
    t : float
        The controller's model time of the first sample computed with them.
    setpoint : float or None, optional
        'topic': the setpoint in force; None by default.

    Returns
    -------
    Sine or SetpointFilter or None
        The reference from ``t`` on.
    """
    kind = values['reference']
    if isinstance(reference, SetpointFilter) and reference.kind == kind:
        reference.retime(t, values['reference_time_constant'])
        if kind == 'step':
            reference.set(t, values['reference_offset'] + values['reference_amplitude'])
        elif setpoint is None:         # no setpoint yet: the offset holds
            reference.set(t, values['reference_offset'])
        return reference
    return make_reference(values, t, setpoint)
