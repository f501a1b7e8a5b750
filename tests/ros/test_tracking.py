"""Tracking on the nodes, on a driven clock (docs/theory.md §9): a reference of the
parameters, a setpoint from the ``reference`` topic and a live change each give the offline
run to 1e-9, from the sample after they came; what was tracked is on ``reference_state``; a
bad setpoint is refused and counted."""
import math

import numpy as np
import pytest

from nftsmc_core.sim import SIGNALS
from nftsmc_ros import interface

from .conftest import assert_same_run, offline


def tracked(loop):
    """{stamp: (r, r', r'', r''', r'''', level)} of what the controller published."""
    return {stamp: values for stamp, _, values in loop.records[interface.REFERENCE_STATE]}


@pytest.mark.parametrize('law', ['nftsmc', 'pole_placement'])
def test_a_sine_is_tracked_on_the_nodes_as_offline(make_loop, law):
    loop = make_loop(law=law, reference='sine', reference_amplitude=0.5,
                     reference_frequency=0.5)
    loop.step(300)
    trace = loop.trace()
    assert_same_run(trace, offline(loop, 300))
    assert np.ptp(trace['r']) > 0.5           # it moved: r came from reference_state
    states = [stamp for stamp, _, _ in loop.records[interface.STATE]]
    assert sorted(tracked(loop)) == states    # one per answered sample, with its stamp


def test_a_setpoint_from_the_topic_applies_from_the_next_sample(make_loop):
    loop = make_loop(reference='topic', reference_time_constant=0.2)
    loop.step(100)
    assert set(v[5] for v in tracked(loop).values()) == {0.0}      # the offset holds
    loop.inject(interface.REFERENCE, interface.Float64(data=0.5))
    loop.step(400)
    assert_same_run(loop.trace(), offline(loop, 500, setpoints={100: 0.5}))
    levels = [tracked(loop)[stamp][5] for stamp, _, _ in loop.records[interface.STATE]]
    assert levels[:100] == [0.0] * 100 and levels[100:] == [0.5] * 400


def test_a_bad_setpoint_is_refused_and_changes_nothing(make_loop):
    loop = make_loop(reference='topic')
    loop.step(50)
    for bad in (math.nan, math.inf, 1e7):          # 1e7: beyond input_limit
        loop.inject(interface.REFERENCE, interface.Float64(data=bad))
    loop.step(50)
    assert_same_run(loop.trace(), offline(loop, 100))
    assert loop.nodes['controller'].stats.total('refused') == 3


def test_a_live_change_of_the_reference_applies_from_the_next_sample(make_loop):
    loop = make_loop(reference='step', reference_amplitude=0.5)
    loop.step(200)
    assert loop.set_parameters('controller', reference_amplitude=1.0,
                               reference_time_constant=0.25)[0].successful
    loop.step(200)
    change = {'reference_amplitude': 1.0, 'reference_time_constant': 0.25}
    assert_same_run(loop.trace(), offline(loop, 400, schedule={200: change}))


def test_a_reference_of_another_kind_is_refused_with_the_choices(make_loop):
    loop = make_loop()
    result = loop.set_parameters('controller', reference='ramp')[0]
    assert not result.successful and 'none, step, sine, topic' in result.reason
    loop.step(20)
    assert_same_run(loop.trace(), offline(loop, 20), names=SIGNALS)
    assert tracked(loop) == {}
