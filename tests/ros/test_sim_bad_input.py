"""Bad input on a clock the test drives: NaN, Inf, huge values, foreign frames, stale and
mistimed stamps on every loop input.  None of it reaches the actuator or the mathematics:
the run equals the clean offline run to 1e-9, and each refusal is counted."""
import math

from std_msgs.msg import Float64

from nftsmc_ros import interface

from .conftest import assert_same_run, offline

MARKER = 50.0        # u of each finite stamped command the plant must refuse
TRAILER = bytes(8)   # after a whole message: rmw sends it, the nodes' decoder refuses it
BAD_STATES = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf),
              (1e300, 0.0, 0.0), (1e10, 1e10, 1e10), (0.0, 0.0, -2e6)]


def foreign(msg, frame='someone_else'):
    msg.header.frame_id = frame
    return msg


def flood(loop):
    """One of each bad message, stamped around the next sample's time."""
    now = loop.now_ns
    following = now + loop.period_ns
    for x in BAD_STATES:
        loop.inject(interface.STATE, interface.state_message(following, x))
    loop.inject(interface.STATE, foreign(interface.state_message(following, (5.0, 5.0, 5.0))))
    loop.inject(interface.STATE, interface.state_message(0, (3.0, -3.0,
                                                             3.0)))      # stale: finite, ours
    for values in ((math.nan, 0.0), (1e300, 1e300), (0.0, math.inf)):
        loop.inject(interface.ESTIMATE,
                    interface.pack(interface.ESTIMATE, following, (*values, 0.0, 0.0, 0.0)))
    loop.inject(interface.ESTIMATE, foreign(interface.pack(interface.ESTIMATE, following,
                                                           (5.0, 5.0, 0.0, 0.0, 0.0))))
    for u in (math.nan, math.inf, -math.inf, 1e300):       # the observer's command input
        loop.inject(interface.COMMAND, Float64(data=u))
    # bytes that are no message of ours, on each stamped raw input (the plant counts its
    # refusal); rmw_fastrtps itself refuses to send a Float64 of the wrong size
    for topic in (interface.STATE, interface.ESTIMATE, interface.CONTROLLER_STATE):
        loop.inject(topic, interface.encode(topic, following, (MARKER,)) + TRAILER)
    # and the other stamped layout: six values on state, three on the twist topics
    loop.inject(interface.STATE, interface.encode(interface.ESTIMATE, following, (MARKER,)))
    for topic in (interface.ESTIMATE, interface.CONTROLLER_STATE):
        loop.inject(topic, interface.encode(interface.STATE,
                                            following if topic == interface.ESTIMATE else now,
                                     (MARKER,)))
    # the plant's stamped command input: non-finite, foreign, an answer to a state 1 s old,
    # one stamped 1 s ahead, one from before the run
    refused = [foreign(interface.pack(interface.CONTROLLER_STATE, now, (MARKER,))),
               interface.pack(interface.CONTROLLER_STATE, now - 10**9, (MARKER,)),
               interface.pack(interface.CONTROLLER_STATE, now + 10**9, (MARKER,)),
               interface.pack(interface.CONTROLLER_STATE, 0, (MARKER,))]
    for u in (math.nan, math.inf):
        loop.inject(interface.CONTROLLER_STATE, interface.pack(interface.CONTROLLER_STATE, now,
                                                               (u,)))
    for msg in refused:
        loop.inject(interface.CONTROLLER_STATE, msg)
    return len(refused) + 2


def test_bad_input_on_every_topic_changes_nothing_and_each_refusal_is_counted(make_loop):
    loop = make_loop()
    loop.step(300)                       # past 1 s: a command 1 s old answers this run
    refused = 0
    for _ in range(20):                  # a flood before each of 20 samples
        refused += flood(loop)
        loop.step(1)
    loop.step(100)
    assert_same_run(loop.trace(), offline(loop, 420))
    applied = [values[1] for _, _, values in loop.records[interface.DISTURBANCE]]
    assert MARKER not in applied and all(math.isfinite(u) for u in applied)
    assert loop.nodes['plant'].refused == refused
    # no bad sample started a new run (a stale stamp 0, a foreign frame)
    assert loop.nodes['controller'].clock.origin_ns == loop.records[interface.DISTURBANCE][0][0]
