"""Fixtures of the ROS tests: the loop on a driven clock (simloop.SimLoop)."""
import numpy as np
import pytest
import rclpy

from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import SIGNALS, simulate

from integration.harness import new_domain

from .simloop import SimLoop

RATE_HZ = 250.0      # behaviour is counted in samples: any rate shows it, a low one is quick


@pytest.fixture
def make_loop():
    """``make_loop(example=1, **parameters)`` -> a started SimLoop at RATE_HZ (unless
    given); every loop is checked for non-finite commands and closed at the end of the
    test."""
    loops = []

    def make(example=1, nodes=('observer', 'controller', 'plant'), ros_args=(), **changes):
        changes.setdefault('rate_hz', RATE_HZ)
        loops.append(SimLoop(example, nodes, ros_args, **changes))
        return loops[-1]
    yield make
    try:
        for loop in loops:         # whatever the test did: never a non-finite command
            commands = [values[0] for _, _, values in loop.records['controller_state']]
            commands += [data for _, _, data in loop.records['command']]
            held = [values[1] for _, _, values in loop.records['disturbance']]
            assert all(np.isfinite(commands)) and all(np.isfinite(held)), \
                'a non-finite command was published or applied'
    finally:
        for loop in loops:
            loop.close()


def offline(loop, samples, **kwargs):
    """The offline simulator's run of ``loop``'s scenario over ``samples`` samples."""
    return simulate(EXAMPLES[loop.example](), loop.values,
                    duration=(samples - 1) / loop.values['rate_hz'], **kwargs)


def assert_same_run(trace, reference, atol=1e-9, names=SIGNALS):
    """Every signal of ``trace`` equals ``reference`` sample for sample within ``atol``
    (NaN where the reference has NaN: a sample nobody answered)."""
    assert trace.t.size == reference.t.size, (trace.t.size, reference.t.size)
    np.testing.assert_allclose(trace.t, reference.t, rtol=0, atol=1e-9, err_msg='t')
    for name in names:
        np.testing.assert_allclose(np.asarray(trace[name], float),
                                   np.asarray(reference[name], float), rtol=0, atol=atol,
                                   equal_nan=True, err_msg=name)


@pytest.fixture
def context(monkeypatch):
    """An initialised context of its own, on a domain of its own, with discovery off."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')      # this process only
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=new_domain())
    yield context
    rclpy.try_shutdown(context=context)
