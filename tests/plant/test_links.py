"""When the plant may start a run: the loop's links and the gate that waits for them, in
calls (ROS-free: no processes, no clock)."""
from nftsmc_plant.links import LoopLinks, StartGate, missing_links

S = 1_000_000_000


def closed(**changes):
    """The links of a closed loop with a recorder (wait_for_subscribers 3), realtime."""
    links = dict(wanted=3, state_readers=3, command_topic='controller_state',
                 command_writers=1, estimate_writers=1, disturbance_readers=1,
                 peers={'observer': 'active', 'controller': 'active'},
                 peer_links={'observer': {'estimate': 2}, 'controller': {'controller_state': 3}})
    return LoopLinks(**{**links, **changes})


def test_a_closed_loop_lacks_nothing_and_each_missing_link_is_named():
    assert missing_links(closed()) == []
    assert missing_links(closed(state_readers=2)) == [
        'state: 2 of 3 readers (wait_for_subscribers)']
    assert missing_links(closed(peers={'observer': 'inactive'})) == [
        'lifecycle: the observer is inactive, not active',
        'lifecycle: the controller is not seen, not active']
    # the readers a peer's writer matched, not the graph's
    assert missing_links(closed(peer_links={'observer': {'estimate': 1},
                                            'controller': {'controller_state': 3}})) == [
        'estimate: 1 of 2 readers (the controller)']
    assert missing_links(closed(clock_readers=0)) == [                      # lockstep
        '/clock: 0 of 1 readers (beyond observer and controller)']


def test_bare_commands_need_the_plant_and_observer_on_command_and_the_rest_on_controller_state():
    links = closed(command_topic='command', peer_links={
        'observer': {'estimate': 2}, 'controller': {'command': 2, 'controller_state': 0}})
    assert missing_links(links) == [
        'controller_state: 0 of 1 readers (beyond observer and controller)']


def test_readers_only_below_two_subscribers():
    assert missing_links(LoopLinks(wanted=1, state_readers=0, command_topic='x')) == [
        'state: 0 of 1 readers (wait_for_subscribers)']
    assert missing_links(LoopLinks(wanted=1, state_readers=1, command_topic='x')) == []


def test_the_gate_tells_what_is_missing_every_period_and_opens_once():
    gate = StartGate(5.0)
    assert gate.check(['a'], 0) == (False, None)          # starts waiting
    assert gate.check(['a'], 4 * S) == (False, None)
    assert gate.check(['a', 'b'], 5 * S) == (False, 'waiting 5 s for the loop: a; b')
    assert gate.check(['a'], 9 * S) == (False, None)
    assert gate.check([], 11 * S) == (True, None) and gate.started
    assert gate.check(['a'], 12 * S) == (True, None)      # open for good
