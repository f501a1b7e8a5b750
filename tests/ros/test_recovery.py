"""Recovery at the next sample after a third of a second without the loop, on a clock the
test drives: the plant stalls, the states of the hole arrive late in one burst, the observer
freezes.  In each, observer and controller use the next sample that comes, and the law runs
on the observer's estimate again from the first sample after the hole: no second of
fallback (a hole of this length came from Fast DDS's shared-memory port check, 333 ms:
docs/reliability.md, "Transport").
"""
import numpy as np

from nftsmc_ros import interface

from .conftest import RATE_HZ
from .test_sim_faults import STALE, flags, stamp, statuses
from .test_stall import stalled_run

HOLE = round(0.333 * RATE_HZ)            # samples in a third of a second
FALLBACK = interface.FLAG_HELD_ESTIMATE | interface.FLAG_NO_ESTIMATE


def answered(loop, first, end):
    """The controller's flags of plant samples first..end-1 (None: not answered)."""
    seen = flags(loop)
    return [seen.get(stamp(loop, k)) for k in range(first, end)]


def on_the_estimate(sources):
    return all(f is not None and not f & FALLBACK for f in sources)


def test_after_the_plant_stalls_a_third_of_a_second_the_next_sample_runs_on_the_estimate(
        make_loop):
    loop = make_loop()
    loop.step(300)
    loop.stall(HOLE)               # nothing runs for 333 ms, then sample 300
    loop.step(100)
    assert stamp(loop, 300) - stamp(loop, 299) == HOLE * loop.period_ns
    assert on_the_estimate(answered(loop, 0, 400))
    # the same run offline: the plant integrates the hole, the loop caps it at max_interval
    trace = loop.trace()
    ours = np.column_stack([trace['x1'], trace['x2'], trace['x3'], trace['u']])
    np.testing.assert_allclose(ours, stalled_run(loop.values, 300, HOLE * loop.period_ns, 401),
                               rtol=0, atol=1e-9)
    assert not statuses(loop, 'safe')


def test_after_a_late_burst_the_first_fresh_sample_runs_on_the_estimate(make_loop):
    # observer and controller get the hole's states late, all at once (a reliable link
    # re-sending): the controller skips those more than max_state_age late, answers the
    # rest on what it has, and the first sample after the burst on the estimate again
    loop = make_loop()
    cut = 250
    restored = cut + HOLE
    loop.step(cut)
    for node in ('observer', 'controller'):
        loop.cut(node, [interface.STATE], hold=True)
    loop.step(HOLE)
    for node in ('observer', 'controller'):
        loop.restore(node, [interface.STATE])
    loop.step(100)
    burst = answered(loop, cut, restored)
    assert burst[:HOLE - STALE - 1] == [None] * (HOLE - STALE - 1)   # too late: skipped
    assert all(f is not None for f in burst[HOLE - STALE - 1:])
    assert on_the_estimate(answered(loop, restored, restored + 100))
    loop.step(round(RATE_HZ))
    assert loop.diagnostics['controller'][-1]['late_total'] == HOLE - STALE - 1


def test_after_the_observer_freezes_a_third_of_a_second_the_next_sample_runs_on_its_estimate(
        make_loop):
    loop = make_loop()
    frozen = 250
    thawed = frozen + HOLE
    loop.step(frozen)
    loop.cut('observer', hold=True)        # it gets nothing, then everything at once
    loop.step(HOLE)
    loop.restore('observer')
    loop.step(100)
    assert any(f is not None and f & FALLBACK for f in answered(loop, frozen, thawed))
    assert on_the_estimate(answered(loop, thawed, thawed + 100))
    assert not statuses(loop, 'safe')
