"""The plant node's two ways of stepping, each to the end of a run of ``duration``.

Lockstep: the three real nodes in this process on one executor, the plant stepping on
each sample's command; the run equals the offline simulator to 1e-9 and ends, through the
plant's ``run_done``, after its last sample.  Realtime: the same on the driven clock of
tests/ros/simloop.py.
"""
import pytest
from rclpy.executors import SingleThreadedExecutor

from nftsmc_analysis.alignment import trace_from_records
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import ControllerOutage, rk4_zoh, simulate
from nftsmc_plant.links import links_of, missing_links
from nftsmc_plant.plant_node import PlantNode
from nftsmc_ros import interface, qos

from .conftest import RATE_HZ, assert_same_run, offline
from .lockstep import Listener, ended, lockstep_values, overrides, spin_until, start_lockstep

def test_a_lockstep_run_equals_the_offline_simulator_and_ends_after_its_last_sample(context):
    values = lockstep_values(duration=1.0, wait_for_subscribers=3)
    executor, listener, nodes = start_lockstep(context, values)
    plant = nodes['plant']
    spin_until(executor, lambda: ended(plant) is not None and listener.statuses
               and listener.statuses[-1]['state'] == 'ended', 'the lockstep run to end')
    assert ended(plant) == 0 and listener.statuses[-1]['t'] == 1.0
    samples = round(values['duration'] * RATE_HZ) + 1          # t = 0 .. 1 s
    reference = simulate(EXAMPLES[1](), values, duration=values['duration'])
    assert_same_run(trace_from_records(listener.records, values), reference)
    # /clock at each sample's time, 0 .. 1 s
    assert sorted(set(listener.clock)) == [round(k * 1e9 / RATE_HZ) for k in range(samples)]
    for node in nodes.values():
        node.destroy_node()
    executor.shutdown()


def test_lockstep_steps_only_on_the_awaited_command_and_resends_a_sample_until_it_comes(
        context):
    values = lockstep_values(wait_for_subscribers=1)
    executor = SingleThreadedExecutor(context=context)
    listener = Listener(context, executor)
    plant = PlantNode(context=context, parameter_overrides=overrides('plant', values))
    executor.add_node(plant)
    answer = listener.node.create_publisher(interface.TwistStamped, interface.CONTROLLER_STATE,
                                            qos.loop_qos('lockstep', True))
    states = listener.records[interface.STATE]
    spin_until(executor, lambda: states, 'sample 0')
    period_ns = round(1e9 / RATE_HZ)
    # not the command of sample 0: another sample's, and a non-finite one
    answer.publish(interface.encode(interface.CONTROLLER_STATE, period_ns, (1.0,)))
    answer.publish(interface.encode(interface.CONTROLLER_STATE, 0, (float('nan'),)))
    spin_until(executor, lambda: len(states) >= 2, 'sample 0 sent again')
    assert [stamp for stamp, _, _ in states] == [0, 0]
    assert states[1][2] == states[0][2] == tuple(float(v) for v in EXAMPLES[1]().x0)
    # sample 0's command, beyond the actuator's range: applied clipped, one step taken
    answer.publish(interface.encode(interface.CONTROLLER_STATE, 0, (1e3,)))
    spin_until(executor, lambda: len(states) >= 3, 'sample 1')
    u_limit = values['u_limit']
    expected = rk4_zoh(EXAMPLES[1](), 0.0, states[0][2], u_limit, 1.0 / RATE_HZ,
                       values['substeps'])
    assert states[2][0] == period_ns
    assert states[2][2] == pytest.approx(tuple(expected), abs=1e-12)
    disturbances = listener.records[interface.DISTURBANCE]
    spin_until(executor, lambda: len(disturbances) >= 3, 'the disturbance of sample 1')
    assert disturbances[2][2][1:] == (u_limit, 1.0 / RATE_HZ)     # u held, its model time
    assert ended(plant) is None            # duration 0: the run goes on
    plant.destroy_node()
    executor.shutdown()


def test_in_realtime_the_truth_is_published_only_while_something_reads_it(make_loop):
    loop = make_loop()
    plant = loop.nodes['plant']
    states, truth = loop.records[interface.STATE], loop.records[interface.DISTURBANCE]
    loop.step(5)
    assert len(truth) == len(states) > 0
    profile = loop.truth_reader.qos_profile
    loop.tester.destroy_subscription(loop.truth_reader)
    loop.spin_until(lambda: plant.outputs.disturbance_readers.count == 0,
                    'the reader of the truth to go')
    sent, published = len(states), len(truth)
    loop.step(5)
    assert len(states) == sent + 5 and len(truth) == published       # states go on, d not
    loop.tester.create_subscription(interface.Vector3Stamped, interface.DISTURBANCE,
                                    lambda msg: None, profile, raw=True)
    loop.spin_until(lambda: plant.outputs.disturbance_readers.count == 1,
                    'a new reader of the truth')
    loop.step(5)
    assert [stamp for stamp, _, _ in truth[published:]] == \
        [stamp for stamp, _, _ in states[-5:]]                         # from the next sample


def test_a_reader_of_the_truth_matched_before_the_run_gets_its_first_sample(make_loop):
    loop = make_loop()
    plant = loop.nodes['plant']
    assert not plant.gate.started
    plant.outputs.disturbance_readers.count = 0     # as if its matched event were not yet taken
    loop.step(3)
    states, truth = loop.records[interface.STATE], loop.records[interface.DISTURBANCE]
    assert states and [stamp for stamp, _, _ in truth] == [stamp for stamp, _, _ in states]


def test_lockstep_clock_keeps_the_history_of_every_loop_topics_writer(context):
    # a recorder that lags behind a lockstep run flat out is re-sent /clock as it is the state
    plant = PlantNode(context=context, parameter_overrides=overrides(
        'plant', lockstep_values(wait_for_subscribers=1)))
    clock, state = plant.stepping.clock_pub.qos_profile, plant.outputs.state.qos_profile
    assert (clock.depth, clock.reliability, clock.durability) == \
        (state.depth, state.reliability, state.durability)
    assert clock.depth > plant.qos.depth               # a writer's, not a reader's
    plant.destroy_node()


def test_a_realtime_run_ends_after_the_sample_at_its_duration(make_loop):
    loop = make_loop(duration=1.0)
    loop.step(round(RATE_HZ) + 10)
    samples = round(RATE_HZ) + 1             # t = 0 .. 1 s
    assert loop.samples == samples           # nothing published after the end
    assert ended(loop.nodes['plant']) == 0
    status = loop.statuses()[-1]
    assert status['state'] == 'ended' and status['t'] == 1.0
    assert status['refused_commands'] == 0 and status['dropped_commands'] == 0
    # what it published and left unanswered, for a bag whose recorder lagged
    assert status['samples'] == samples and status['unanswered'] == 0
    assert_same_run(loop.trace(), offline(loop, samples))


def test_the_end_of_a_run_counts_the_samples_left_unanswered(make_loop):
    loop = make_loop(duration=1.0)
    loop.step(100)
    loop.cut('plant', [interface.CONTROLLER_STATE])     # its commands lost from now on
    loop.step(round(RATE_HZ))
    status = loop.statuses()[-1]
    assert status['state'] == 'ended' and status['samples'] == round(RATE_HZ) + 1
    # samples 100..250 went unanswered; each counts when the next goes out: the last has none
    assert status['unanswered'] == round(RATE_HZ) - 100


@pytest.mark.parametrize('source', ['stamped', 'bare'])
def test_realtime_timing_stats_count_every_answer_from_either_command_source(make_loop, source):
    loop = make_loop(duration=1.0, command_source=source, timing_stats=True)
    loop.step(round(RATE_HZ) + 10)
    samples = round(RATE_HZ) + 1
    assert loop.samples == samples
    timing = loop.statuses()[-1]['timing']
    # on the driven clock each answer comes before the next sample, at its state's time;
    # the summary is taken as the last sample goes out, before its answer
    assert timing['samples'] == samples and timing['answered'] == samples - 1
    assert timing['latency_max_ms'] == 0.0 and timing['late'] == 0
    assert timing['period_max_ms'] == pytest.approx(1e3 / RATE_HZ)
    assert_same_run(loop.trace(), offline(loop, samples))


def test_the_run_starts_only_once_every_link_of_the_loop_is_in_place(context):
    # a recorder-like third reader (wait_for_subscribers 3): each link is added in turn,
    # and until the last the plant sends nothing and names what it lacks
    values = lockstep_values(wait_for_subscribers=3)
    executor = SingleThreadedExecutor(context=context)
    # state, estimate, controller_state, ...; /clock last
    listener = Listener(context, executor, clock=False)
    plant = PlantNode(context=context, parameter_overrides=overrides('plant', values))
    executor.add_node(plant)
    node, profile = listener.node, qos.loop_qos('lockstep', True)
    reader = qos.loop_qos('lockstep')
    links = [
        ('state: 1 of 3 readers', lambda: node.create_subscription(
            interface.Vector3Stamped, interface.STATE, lambda _: None, reader)),
        ('state: 2 of 3 readers', lambda: node.create_subscription(
            interface.Vector3Stamped, interface.STATE, lambda _: None, reader)),
        ('controller_state: the plant has no matched writer', lambda: node.create_publisher(
            interface.TwistStamped, interface.CONTROLLER_STATE, profile)),
        ('estimate: no writer', lambda: node.create_publisher(interface.TwistStamped,
                                                              interface.ESTIMATE,
                                                              profile)),
        # the readers the observer's and controller's writers matched: their lifecycle's links
        ('lifecycle: the observer is not seen', lambda: announce('observer', estimate=1)),
        ('estimate: 1 of 2 readers', lambda: announce('observer', estimate=2)),
        ('lifecycle: the controller is not seen', lambda: announce('controller',
                                                                   controller_state=2)),
        ('controller_state: 2 of 3 readers', lambda: announce('controller', controller_state=3)),
        # the recorder's sim time: matched late, it would miss the run's first samples
        ('/clock: 0 of 1 readers', listener.listen_to_clock),
    ]
    lifecycle = node.create_publisher(interface.String, interface.LIFECYCLE,
                                      qos.CONFIG_QOS)

    def announce(kind, **links):
        lifecycle.publish(interface.lifecycle_message(kind, 'active', 'activate', 0,
                                                      links=links))
    for lacking, add in links:
        spin_until(executor, lambda: any(lacking in m for m in missing_links(links_of(plant))),
                   f'the plant to lack {lacking!r}')
        assert not plant.gate.started and not listener.records[interface.STATE]
        add()
    spin_until(executor, lambda: listener.records[interface.STATE],
               'sample 0 once the loop closed')
    assert plant.gate.started and missing_links(links_of(plant)) == []
    spin_until(executor, lambda: listener.clock, 'the /clock of sample 0')
    assert listener.clock[0] == 0
    plant.destroy_node()
    executor.shutdown()


def test_the_interval_after_a_command_is_integrated_when_it_comes_not_at_the_tick(make_loop):
    loop = make_loop()
    loop.step(50)
    plant = loop.nodes['plant']
    # the spans integrated to reach a tick (AheadMotion.advance), not those ahead
    motion, at_tick, advancing = plant.stepping.motion, [], []
    steps, advance = motion.steps, motion.advance
    motion.steps = lambda span: (advancing and at_tick.append(span), steps(span))[1]
    motion.advance = lambda *args: (advancing.append(1), advance(*args), advancing.clear())[1]
    loop.step(100)
    # each command came with its state (the driven clock), so every tick published the
    # state integrated ahead: none integrated at the tick
    assert at_tick == []
    loop.destroy('controller')
    loop.step(10)
    # no command: each tick integrates its period, but the first: the last command's
    # interval was integrated ahead
    assert len(at_tick) == 9
    assert_same_run(loop.trace(), offline(loop, 50 + 100 + 10, outages=[
        ControllerOutage(150)]))
