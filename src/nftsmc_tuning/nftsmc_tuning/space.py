"""The search space: which gains are tuned and between which bounds.

Every tunable gain is a parameter of the schema (:mod:`nftsmc_core.params`); its
default bounds narrow the schema's admissible range to where the examples' gains
live, a decade or so either side of the paper's values.  Positive gains are searched
on a log scale (a gain of 0.2 and one of 5 are equally plausible); the exponent η is
searched linearly inside (1/2, 1).
"""
from dataclasses import dataclass
import math

from nftsmc_core import params as schema

from . import TuningError

__all__ = ['Bound', 'DEFAULT_BOUNDS', 'DEFAULT_GAINS', 'TUNABLE', 'SearchSpace', 'parse_bound']


@dataclass(frozen=True)
class Bound:
    """The interval a gain is searched in; ``log``: sampled on a log scale."""

    low: float
    high: float
    log: bool = True

    def clip(self, value):
        return min(max(value, self.low), self.high)

    def text(self):
        return f'[{self.low:g}, {self.high:g}]' + (' log' if self.log else '')


# name -> default bounds.  The observer's k, β, ε and the controller's κ, γ, λ, μ, η, c1, c0
# are tuned by default; the boundary layers Φ, Φ_o only on request (0 = the paper's sgn,
# so their range starts at 0 and is searched linearly).
DEFAULT_BOUNDS = {
    'kappa': Bound(0.1, 10.0),
    'gamma': Bound(0.1, 20.0),
    'lambda': Bound(1.0, 30.0),
    'mu': Bound(0.1, 10.0),
    'eta': Bound(0.55, 0.95, log=False),
    'c1': Bound(0.5, 12.0),
    'c0': Bound(0.5, 12.0),
    'k': Bound(0.2, 20.0),
    'beta': Bound(0.1, 5.0),
    'epsilon': Bound(0.1, 10.0),
    'phi': Bound(0.0, 1.0, log=False),
    'phi_o': Bound(0.0, 1.0, log=False),
}
DEFAULT_GAINS = ('kappa', 'gamma', 'lambda', 'mu', 'eta', 'c1', 'c0', 'k', 'beta', 'epsilon')
TUNABLE = tuple(DEFAULT_BOUNDS)
_SPECS = {spec.name: spec for spec in schema.SCHEMA}


def parse_bound(text):
    """``NAME=LOW:HIGH`` -> (name, Bound); raises :class:`TuningError` saying what is wrong."""
    name, sep, interval = text.partition('=')
    low_text, colon, high_text = interval.partition(':')
    name = name.strip()
    if not sep or not colon or not name:
        raise TuningError(f'bound {text!r} is not NAME=LOW:HIGH (e.g. kappa=0.2:5)')
    try:
        low, high = float(low_text), float(high_text)
    except ValueError:
        raise TuningError(f'bound {text!r}: LOW and HIGH must be numbers') from None
    _check_name(name)
    if not (math.isfinite(low) and math.isfinite(high)) or low >= high:
        raise TuningError(f'bound {text!r}: needs finite LOW < HIGH')
    spec = _SPECS[name]
    for value in (low, high):
        reason = spec.check(value)
        if reason:
            raise TuningError(f'bound {text!r}: {reason}')
    # a log scale needs a positive interval; a range from 0 (Φ, Φ_o) is searched linearly
    return name, Bound(low, high, log=DEFAULT_BOUNDS[name].log and low > 0)


def _check_name(name):
    if name not in _SPECS:
        raise TuningError(f'unknown parameter {name!r}; tunable: {", ".join(TUNABLE)}')
    if name not in DEFAULT_BOUNDS:
        raise TuningError(f'{name!r} is not a tunable gain; tunable: {", ".join(TUNABLE)}')


@dataclass(frozen=True)
class SearchSpace:
    """The tuned gains in order, each with its :class:`Bound`."""

    bounds: tuple          # ((name, Bound), ...)

    @classmethod
    def build(cls, gains=DEFAULT_GAINS, bounds=()):
        """The space of ``gains`` (names) with their default bounds, then ``bounds``
        (``NAME=LOW:HIGH`` texts) over them; a bound for a gain not in ``gains`` adds it."""
        chosen = {}
        for name in gains:
            _check_name(name)
            chosen[name] = DEFAULT_BOUNDS[name]
        bounded = set()
        for text in bounds:
            name, bound = parse_bound(text)
            if name in bounded:
                raise TuningError(f'--bound {name} given twice')
            bounded.add(name)
            chosen[name] = bound
        if not chosen:
            raise TuningError('no gain to tune')
        return cls(tuple(chosen.items()))

    @property
    def names(self):
        return tuple(name for name, _ in self.bounds)

    def bound(self, name):
        return dict(self.bounds)[name]

    def distributions(self):
        """{name: optuna FloatDistribution} of the space."""
        import optuna
        return {name: optuna.distributions.FloatDistribution(b.low, b.high, log=b.log)
                for name, b in self.bounds}

    def clip(self, values):
        """The gains of ``values`` moved inside the bounds (a start point for the search)."""
        return {name: b.clip(float(values[name])) for name, b in self.bounds}

    def describe(self):
        """{name: 'low, high, scale'} for reports and the study's stored settings."""
        return {name: b.text() for name, b in self.bounds}
