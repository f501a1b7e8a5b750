"""Shared closed-loop runs for the core tests, and a mapping that logs what is read.

The 10 s closed-loop simulations are the expensive part of the suite, so each
configuration is simulated once per session and shared by every test that
inspects it.
"""
import pytest

from nftsmc_core import params as schema
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate

#: Length of the convergence runs: long enough to see ‖x‖ < 1e-2 reached before 6 s *and kept*.
CONVERGENCE_DURATION = 10.0


@pytest.fixture(scope='session')
def closed_loop_run():
    """``closed_loop_run(example, derivative_mode)`` -> cached 10 s NFTSMC trace with the paper's
    parameters of that example (``params.for_example``)."""
    cache = {}

    def get(example, derivative_mode='analytic'):
        key = (example, derivative_mode)
        if key not in cache:
            params = schema.validate({**schema.for_example(example),
                                      'derivative_mode': derivative_mode})
            assert params['law'] == 'nftsmc'
            cache[key] = simulate(EXAMPLES[example](), params, duration=CONVERGENCE_DURATION)
        return cache[key]

    return get


class _ReadLog(dict):
    """A parameter mapping that records the names read from it."""

    def __init__(self, values, read):
        super().__init__(values)
        self.read = read

    def __getitem__(self, name):
        self.read.add(name)
        return super().__getitem__(name)


@pytest.fixture
def names_read():
    """``(read, logged)``: ``logged(mapping)`` is a copy of the mapping that adds every
    name looked up in it to the set ``read``."""
    read = set()
    return read, lambda values: _ReadLog(values, read)
