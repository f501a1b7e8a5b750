"""The uncertainty set a candidate is scored over, and the Monte-Carlo batch drawn from it.

Each run of a batch has its own

* initial state: the plant's x(0) plus U(-spread, spread) in each component;
* disturbance phase: U(0, 2π), for a plant whose factory takes ``phase`` (the paper's
  examples do: d0 = 0.6 sin(10 t + φ), -0.8 cos(5 t + φ));
* true f and b: (1 + δf) f and (1 + δb) b with δf ~ U(-f_scale, f_scale) and
  δb ~ U(-b_scale, b_scale).  Observer and controller keep the nominal f and b, so
  the model error lands in the lumped disturbance the observer has to estimate:
  the true plant's d is the nominal d + δf f + δb b u.

The batch is drawn once from the seed and every candidate is scored on the same
runs (common random numbers): two candidates differ by their gains, not by luck.
"""
from dataclasses import dataclass, replace
import inspect

import numpy as np

from nftsmc_core.plants import Plant, load_plant, plant_target

from . import TuningError

__all__ = ['UncertaintySet', 'Batch', 'plant_factory', 'draw_batch', 'perturbed_plant']


@dataclass(frozen=True)
class UncertaintySet:
    """Half-widths of the uniform draws; ``phase``: draw the disturbance phase."""

    x0_spread: float = 0.5
    f_scale: float = 0.2
    b_scale: float = 0.2
    phase: bool = True

    def __post_init__(self):
        for name in ('x0_spread', 'f_scale', 'b_scale'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise TuningError(f'{name} must be a finite number >= 0, got {value!r}')
        if self.b_scale >= 1.0:
            # (1 + δb) b must keep the sign of b: the controller divides by b
            raise TuningError(f'b uncertainty must be below 1 (100 %), got {self.b_scale:g}')

    def describe(self):
        return {'x0_spread': self.x0_spread, 'f_scale': self.f_scale,
                'b_scale': self.b_scale, 'phase': self.phase}


@dataclass(frozen=True)
class Batch:
    """One Monte-Carlo batch: x0 of shape (3, N), phase, δf and δb of shape (N,)."""

    x0: np.ndarray
    phase: np.ndarray
    delta_f: np.ndarray
    delta_b: np.ndarray

    @property
    def runs(self):
        return self.x0.shape[1]


def plant_factory(spec):
    """``factory(phase) -> Plant`` for a model spec ('example1', 'module:attribute'), and
    whether the factory really takes the phase (a user plant may not)."""
    try:
        plant, target = load_plant(spec), plant_target(spec)
    except ValueError as exc:
        raise TuningError(str(exc)) from None
    if callable(target) and not isinstance(target, Plant) and _takes_phase(target):
        return (lambda phase: target(phase=phase)), True
    return (lambda phase: plant), False


def _takes_phase(function):
    try:
        return 'phase' in inspect.signature(function).parameters
    except (TypeError, ValueError):
        return False


def draw_batch(uncertainty, runs, seed, x0):
    """``runs`` draws from ``uncertainty`` around the nominal ``x0``, from ``seed`` (an int
    or a sequence of ints, as numpy.random.default_rng takes)."""
    rng = np.random.default_rng(seed)
    spread = uncertainty.x0_spread
    offsets = rng.uniform(-spread, spread, (3, runs))
    phase = rng.uniform(0.0, 2 * np.pi, runs) if uncertainty.phase else np.zeros(runs)
    delta_f = rng.uniform(-uncertainty.f_scale, uncertainty.f_scale, runs)
    delta_b = rng.uniform(-uncertainty.b_scale, uncertainty.b_scale, runs)
    return Batch(np.asarray(x0, dtype=float)[:, None] + offsets, phase, delta_f, delta_b)


def perturbed_plant(factory, batch):
    """The true plant of each run of ``batch``: nominal f and b for observer and controller,
    the lumped d grown by δf f + δb b u."""
    nominal = factory(batch.phase)
    delta_f, delta_b = batch.delta_f, batch.delta_b
    f, b, d = nominal.f, nominal.b, nominal.d

    def d_true(t, x, u):
        return d(t, x, u) + delta_f * f(t, x) + delta_b * b(t, x) * u

    # no scalar twin: the batch runs on numpy arrays, or compiled with the same d
    compiled = nominal.compiled and nominal.compiled.perturbed(delta_f, delta_b)
    return replace(nominal, d=d_true, scalar=None, compiled=compiled,
                   info={**nominal.info, 'uncertainty': 'delta_f f + delta_b b u in d'})
