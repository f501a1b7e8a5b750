"""What the tuner's tests share: a synthetic objective with a known optimum, and a tiny
real problem (8 runs, 6 s at 250 Hz, 2 RK4 substeps: half a second per candidate), and
files built once per test session however many pytest-xdist workers share it."""
import fcntl
import json
import math
import os

import pytest

from nftsmc_core.params import for_example, validate
from nftsmc_tuning.objective import Problem
from nftsmc_tuning.uncertainty import UncertaintySet

#: the synthetic bowl's minimum
OPTIMUM = {'kappa': 2.0, 'lambda': 8.0}
#: a tiny real tuning problem on the command line
TINY = ['--runs', '8', '--duration', '6', '--rate', '250', '--validate-runs', '8',
        'substeps=2']


def bowl(gains):
    """A quadratic bowl in log κ, log λ with its minimum at OPTIMUM; κ > 4 is infeasible
    (and scores better there, so a search that ignored feasibility would go there)."""
    value = sum(math.log(gains[name] / OPTIMUM[name]) ** 2 for name in OPTIMUM)
    infeasible = gains['kappa'] > 4.0
    return {'values': {'settle': value - 5.0 * infeasible,
                       'peak_u': gains['kappa'] + 0.0 * value},
            'feasible': not infeasible, 'violation': float(infeasible) * (gains['kappa'] - 4.0),
            'worker': 'local', 'seconds': 0.0}


def trade_off(gains):
    """Two objectives in conflict: κ down is better for one, up for the other."""
    kappa = gains['kappa']
    return {'values': {'settle': kappa, 'peak_u': 1.0 / kappa + 0.1 * gains['lambda']},
            'feasible': True, 'violation': 0.0, 'worker': 'local', 'seconds': 0.0}


@pytest.fixture
def tiny_problem():
    params = validate({**for_example(1), 'rate_hz': 250.0, 'substeps': 2})
    return Problem('example1', dict(params), UncertaintySet(), runs=8, seed=0, duration=6.0,
                   u_max=100.0)


def once_per_session(tmp_path_factory, name, build):
    """``(folder, result)``: ``result = build(folder)`` (JSON-able), built once per test
    session into the folder ``name``, even when several pytest-xdist workers ask for it:
    the first builds it, under a lock that the others wait on, then they read it.  A
    module-scoped fixture is otherwise built again by every worker that runs one of its
    tests; its users must only read the folder."""
    if 'PYTEST_XDIST_WORKER' not in os.environ:
        folder = tmp_path_factory.mktemp(name)
        return folder, build(folder)
    shared = tmp_path_factory.getbasetemp().parent     # this session's, shared by its workers
    folder, done = shared / name, shared / f'{name}.json'
    with open(shared / f'{name}.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)               # released when the file is closed
        if not done.exists():
            if folder.exists():
                raise RuntimeError(f'{folder}: an earlier build of it failed (see the other '
                                   'worker\'s error)')
            folder.mkdir()
            done.write_text(json.dumps(build(folder)))
    return folder, json.loads(done.read_text())
