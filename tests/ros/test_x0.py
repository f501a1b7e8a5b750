"""The plant's initial state ``x0``: the run starts from it, and setting it on a running plant
starts a new run from it that observer and controller follow (the dashboard's "new run"),
counted in samples on the driven clock (realtime) and to its end in lockstep."""
from rclpy.parameter import Parameter

from nftsmc_analysis.alignment import trace_from_records
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate
from nftsmc_ros import interface

from .conftest import RATE_HZ, assert_same_run, offline
from .lockstep import ended, lockstep_values, spin_until, start_lockstep

X0 = (0.5, -0.5, 0.25)


def run_starts(loop):
    return [s for s in loop.statuses() if s.get('reason') == 'run starts']


def test_the_plant_starts_from_x0_as_the_offline_simulator_does(make_loop):
    loop = make_loop(x0=X0)
    loop.step(200)
    trace = loop.trace()
    assert (trace['x1'][0], trace['x2'][0], trace['x3'][0]) == X0
    assert_same_run(trace, offline(loop, 200))


def test_setting_x0_on_a_running_plant_starts_a_new_run_from_it(make_loop):
    loop = make_loop()
    loop.step(150)
    first = run_starts(loop)
    assert len(first) == 1
    result, = loop.set_parameters('plant', x0=X0)
    assert result.successful, result.reason
    loop.step(300)
    starts = run_starts(loop)
    assert len(starts) == 2 and starts[1]['run'] != first[0]['run']
    assert loop.samples == 450               # one sample a period throughout, none lost
    # from its first sample the new run is the offline run from X0: observer and controller
    # re-initialised with it, the plant's model time and held u started again
    new_run = loop.trace(since=starts[1]['first_stamp'])
    reference = simulate(EXAMPLES[1](), {**loop.values, 'x0': X0}, duration=299 / 250.0)
    assert_same_run(new_run, reference)
    # ... and ends with the old run's last sample before it
    assert loop.trace().t.size == 450
    # the plant's config with the new x0 applies from the new run's first sample
    assert loop.configs('plant')[-1].applies_from == starts[1]['first_stamp']


def test_the_same_x0_again_starts_the_same_transient_again(make_loop):
    loop = make_loop(x0=X0)
    loop.step(100)
    loop.set_parameters('plant', x0=X0)
    loop.step(100)
    starts = run_starts(loop)
    assert len(starts) == 2
    again = loop.trace(since=starts[1]['first_stamp'])
    assert_same_run(again, offline(loop, 100))


def test_a_bad_x0_is_refused_with_a_reason_and_the_run_goes_on(make_loop):
    loop = make_loop()
    loop.step(50)
    for bad, reason in (((1.0, 2.0), 'x0 needs 3 values'), ((1.0, 2.0, 2e6), 'outside'),
                        ('zero', 'Wrong parameter type')):
        result, = loop.set_parameters('plant', x0=bad)
        assert not result.successful and reason in result.reason, result.reason
    loop.step(50)
    assert len(run_starts(loop)) == 1
    assert_same_run(loop.trace(), offline(loop, 100))


def test_setting_x0_in_lockstep_starts_a_run_that_continues_the_clock_and_is_the_offline_run(
        context):
    values = lockstep_values(duration=0.4, wait_for_subscribers=3)
    executor, listener, nodes = start_lockstep(context, values)
    plant = nodes['plant']
    spin_until(executor, lambda: plant.stepping.k >= 40, 'forty lockstep samples')
    assert plant.set_parameters([Parameter('x0', value=list(X0))])[0].successful
    spin_until(executor, lambda: ended(plant) is not None and listener.statuses
               and listener.statuses[-1]['state'] == 'ended', 'the lockstep run to end')
    starts = [s for s in listener.statuses if s.get('reason') == 'run starts']
    assert [s['first_stamp'] for s in starts][0] == 0 and len(starts) == 2
    first = starts[1]['first_stamp']
    period_ns = round(1e9 / RATE_HZ)
    for topic, rows in listener.records.items():
        if topic == interface.REFERENCE_STATE:
            assert rows == []                    # a regulator tracks nothing
            continue
        stamps = [row[0] for row in rows]
        old = sorted({s for s in stamps if s < first})
        # the old run up to the sample whose command was awaited, one sample skipped, the
        # new run from there: no stamp of one run is a stamp of the other
        assert old == [k * period_ns for k in range(len(old))], topic
        assert first == old[-1] + 2 * period_ns, topic
    records = {topic: [row for row in rows if row[0] >= first]
               for topic, rows in listener.records.items()}
    trace = trace_from_records(records, values)
    assert trace.t.size == round(values['duration'] * RATE_HZ) + 1      # to its end
    assert (trace['x1'][0], trace['x2'][0], trace['x3'][0]) == X0
    # the whole new run is the offline run from X0: nothing of the old one is taken for it
    reference = simulate(EXAMPLES[1](), {**values, 'x0': X0}, duration=values['duration'])
    assert_same_run(trace, reference)
    for node in nodes.values():
        node.destroy_node()
    executor.shutdown()


def test_a_new_run_counts_its_own_samples_and_unanswered_ones_at_its_end(make_loop):
    loop = make_loop(duration=1.0)
    loop.step(100)
    loop.cut('plant', [interface.CONTROLLER_STATE])     # 20 samples unanswered in run one
    loop.step(20)
    loop.restore('plant', [interface.CONTROLLER_STATE])
    loop.step(10)
    result, = loop.set_parameters('plant', x0=X0)
    assert result.successful, result.reason
    loop.step(round(RATE_HZ) + 10)
    (ended,) = [s for s in loop.statuses() if s['state'] == 'ended']
    assert ended['samples'] == round(RATE_HZ) + 1 and ended['unanswered'] == 0
