"""The three nodes on a clock the test drives equal the offline simulator: a normal run, a
live re-tuning and a rejected one, counted in samples."""
import pytest

from nftsmc_core.sim import SIGNALS
from nftsmc_ros import interface

from integration.harness import ROOT

from .conftest import assert_same_run, offline


@pytest.mark.parametrize('example', [1, 2])
def test_realtime_nodes_on_a_driven_clock_equal_the_offline_simulator(make_loop, example):
    loop = make_loop(example)
    loop.step(500)
    assert loop.samples == 500          # one sample per period, none lost, none repeated
    assert_same_run(loop.trace(), offline(loop, 500))


def test_the_controller_answers_a_state_without_waiting_for_its_estimate(make_loop):
    # two messages in sequence per sample: state -> controller -> plant; the estimate of
    # the sample travels beside them and the controller completes it (docs/theory.md §6)
    loop = make_loop()
    loop.step(100)
    loop.cut('controller', [interface.ESTIMATE], hold=True)
    answered = len(loop.records[interface.CONTROLLER_STATE])
    loop.step(1)
    assert len(loop.records[interface.CONTROLLER_STATE]) == answered + 1
    assert loop.records[interface.CONTROLLER_STATE][-1][0] == loop.records[interface.STATE][-1][0]
    loop.restore('controller', [interface.ESTIMATE])
    loop.step(99)
    assert_same_run(loop.trace(), offline(loop, 200))
    # every completed estimate was the observer's own, when that came
    assert loop.nodes["controller"].pairing.mismatched == 0


def test_a_state_overtaken_while_waiting_is_one_longer_step_of_the_completion_counted(
        make_loop):
    # the observer's estimates of samples 100-102 come late: 101 is overtaken by 102 while
    # both wait, and 102 is completed from 100 over the two periods as soon as the estimate
    # of 100 is there; the observer's own estimate of 102 then shows the difference
    loop = make_loop()
    loop.step(100)
    loop.cut('controller', [interface.ESTIMATE], hold=True)
    loop.step(3)
    answered = {stamp for stamp, _, _ in loop.records[interface.CONTROLLER_STATE]}
    stamps = [stamp for stamp, _, _ in loop.records[interface.STATE]]
    assert stamps[100] in answered and not {stamps[101], stamps[102]} & answered
    loop.restore('controller', [interface.ESTIMATE])
    answered = [stamp for stamp, _, _ in loop.records[interface.CONTROLLER_STATE]]
    assert answered[-1] == stamps[102] and stamps[101] not in answered
    controller = loop.nodes['controller']
    assert controller.pairing.completed[0] == stamps[102] and controller.pairing.mismatched == 1
    loop.step(50)
    assert controller.pairing.mismatched == 1


def test_a_state_only_the_controller_lost_is_one_longer_step_and_is_counted(make_loop):
    # the observer took sample 100, the controller lost it and that estimate comes late: it
    # completes 101 from 99 over the two periods (it lacks state 100), answering at once;
    # the observer's own estimate of 101 then shows the difference, counted once
    loop = make_loop()
    loop.step(100)
    loop.cut('controller', [interface.STATE])
    loop.cut('controller', [interface.ESTIMATE], hold=True)
    loop.step(1)
    loop.restore('controller', [interface.STATE])
    loop.step(1)
    stamps = [stamp for stamp, _, _ in loop.records[interface.STATE]]
    assert loop.records[interface.CONTROLLER_STATE][-1][0] == stamps[101]
    controller = loop.nodes['controller']
    assert controller.pairing.mismatched == 0
    loop.restore('controller', [interface.ESTIMATE])
    assert controller.pairing.mismatched == 1
    loop.step(50)
    assert controller.pairing.mismatched == 1
    assert controller.pairing.completed[0] == loop.records[interface.STATE][-1][0]


def test_a_live_change_of_an_observer_gain_reaches_the_controllers_completion(make_loop):
    loop = make_loop()
    loop.step(300)
    assert loop.set_parameters('observer', beta=2.5, k=4.0)[0].successful
    loop.step(200)
    assert_same_run(loop.trace(), offline(loop, 500, schedule={300: {'beta': 2.5, 'k': 4.0}}))
    # the observer's config at start and at each of the two sets, then once with sample 300,
    # the first estimated with both
    assert [c.applies_from for c in loop.configs('observer')] == \
        [None, None, None, loop.records[interface.STATE][300][0]]


@pytest.mark.parametrize('example', [1, 2])
def test_the_parameter_files_of_the_examples_start_the_nodes_with_the_papers_values(
        make_loop, example):
    config = ROOT / 'src' / 'nftsmc_bringup' / 'config' / f'example{example}.yaml'
    loop = make_loop(example, ros_args=['--params-file', str(config)])
    loop.step(200)
    for name, node in loop.nodes.items():
        assert node.params.values == {k: loop.values[k] for k in node.params.values}, name
    assert_same_run(loop.trace(), offline(loop, 200))


@pytest.mark.parametrize('law', ['ftsmc', 'pole_placement', 'smc'])
def test_every_law_runs_on_the_nodes_as_offline(make_loop, law):
    loop = make_loop(law=law)
    loop.step(200)
    assert_same_run(loop.trace(), offline(loop, 200))


@pytest.mark.parametrize('change', [{'kappa': 3.0}, {'lambda': 4.0},
                                    {'kappa': 3.0, 'lambda': 4.0}],
                         ids=['kappa', 'lambda', 'kappa+lambda atomically'])
def test_a_live_change_applies_from_the_next_sample_all_at_once(make_loop, change):
    loop = make_loop()
    loop.step(300)
    results = loop.set_parameters('controller', atomically=len(change) > 1, **change)
    assert all(r.successful for r in (results if isinstance(results, list) else [results]))
    loop.step(200)
    # set between samples 299 and 300: sample 300 is the first computed with it (ṡ is not on
    # a topic: the trace derives it from w and s with the λ the run started with)
    names = [n for n in SIGNALS if n != 's_dot' or 'lambda' not in change]
    assert_same_run(loop.trace(), offline(loop, 500, schedule={300: change}), names=names)
    # ... and the controller's next config says so, with all of the change
    start, accepted, changed = loop.configs('controller')
    assert start.applies_from is accepted.applies_from is None
    assert changed.applies_from == loop.records[interface.STATE][300][0]
    assert {k: changed.parameters[k] for k in change} == change


REJECTED = [({'eta': 1.2}, 'eta'), ({'gamma': -1.0}, 'gamma'), ({'kappa': 'abc'}, 'type'),
            ({'p0': 7}, 'p0'), ({'eta': 0.5}, 'eta'), ({'law': 'pid'}, 'law'),
            ({'kappa': 2.0, 'eta': 1.5}, 'eta'), ({'model': 'example2'}, 'read-only'),
            ({'kappa': float('nan')}, 'kappa'), ({'no_such_gain': 1.0}, 'undeclared'),
            ({'use_sim_time': False}, 'use_sim_time')]


def test_rejected_changes_come_back_with_their_reason_and_change_nothing(make_loop):
    loop = make_loop()
    loop.step(100)
    for change, word in REJECTED:
        node = 'observer' if 'p0' in change else 'controller'
        result = loop.set_parameters(node, atomically=True, **change)
        assert not result.successful and word in result.reason, (change, result.reason)
        loop.step(10)            # rejected between two samples, ten apart
    for name in ('controller', 'observer'):
        node = loop.nodes[name]
        assert node.params.values == {k: loop.values[k] for k in node.params.values}
    samples = 100 + 10 * len(REJECTED)
    assert_same_run(loop.trace(), offline(loop, samples))
