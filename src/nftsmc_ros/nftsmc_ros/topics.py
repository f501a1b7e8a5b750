"""The topic contract as data: each topic's type, fields, QoS, rate, writers and readers.

The tables of docs/nodes.md and README are generated from this, from
:data:`nftsmc_ros.interface.FIELDS` and the QoS definitions (``nftsmc tables``), and a
docs test fails when a table differs from them.
"""
from collections import namedtuple

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from . import interface, qos
from .diagnostics import TOPIC as DIAGNOSTICS

__all__ = ['Topic', 'TOPICS', 'LOOP_NODES', 'field_text', 'qos_text']

LOOP_NODES = ('plant', 'observer', 'controller')

#: What each stamped field carries (the names of interface.FIELDS)
FIELD_DOCS = {
    'x1': 'x1', 'x2': 'x2', 'x3': 'x3',
    'd': 'true lumped d', 'u_held': 'u held at the sample',
    't_model': "the plant's model time t (s since its run start)",
    'd_hat_f': 'd̂_f', 'd_hat_f_dot': "d̂_f'", 'd_hat': 'raw d̂ (Eq. 15)',
    's_o': 's_o (Eq. 13)', 'z': 'z (Eq. 14)',
    'u': 'u', 'udot': 'u̇', 's': 's', 'sigma': 'σ (Eq. 26)', 'w': 'w = ṡ + λs',
    'r': 'r', 'r_dot': "r'", 'r_ddot': "r''", 'r_dddot': "r'''", 'r_ddddot': "r''''",
    'r_level': "the level r is set to (a step's or setpoint's, a sine's offset)",
    'flags': f'flags ({interface.FLAG_SATURATED} saturated, {interface.FLAG_HELD} held: '
             f'non-finite u refused, {interface.FLAG_NO_ESTIMATE} no estimate used, '
             f'{interface.FLAG_HELD_ESTIMATE} the observer was silent: its last estimate held)',
}

#: ``writers`` and ``readers``: ((node, note), ...), the note '' or when or what for.
#: ``qos``: 'loop' (qos.loop_qos, realtime / lockstep), 'lockstep' (lockstep only),
#: 'latched' (qos.CONFIG_QOS) or 'default' (depth 10: the ROS default, reliable and
#: volatile, what ``ros2 topic pub`` offers).
Topic = namedtuple('Topic', 'name type fields qos rate writers readers')

_REALTIME_BARE = 'realtime with `command_source: bare`'
TOPICS = (
    Topic(interface.STATE, 'geometry_msgs/msg/Vector3Stamped', None, 'loop',
          'one per sample (`rate_hz`: 1 kHz in the examples\' files, 750 Hz in the '
          'realtime main job)', (('plant', ''),),
          (('observer', ''), ('controller', ''))),
    Topic(interface.DISTURBANCE, 'geometry_msgs/msg/Vector3Stamped', None, 'loop',
          'one per sample (realtime: while something reads it)',
          (('plant', 'realtime: while something reads it'),), ()),
    Topic(interface.ESTIMATE, 'geometry_msgs/msg/TwistStamped', None, 'loop',
          'one per state sample',
          (('observer', ''),), (('controller', ''),)),
    Topic(interface.CONTROLLER_STATE, 'geometry_msgs/msg/TwistStamped', None, 'loop',
          'one per answered sample', (('controller', ''),),
          (('plant', 'the stamped u'), ('observer', 'the stamped u'))),
    Topic(interface.COMMAND, 'std_msgs/msg/Float64',
          "data = u (the contract's control topic; the loop itself applies the stamped u of "
          '`controller_state`, and the recorder does not take it)', 'loop',
          'one per answered sample, while something reads it',
          (('controller', 'while something reads it'),),
          (('plant', _REALTIME_BARE), ('observer', _REALTIME_BARE))),
    Topic(interface.REFERENCE_STATE, 'geometry_msgs/msg/TwistStamped', None, 'loop',
          'one per answered sample while the controller tracks a reference (`reference` '
          'not none)', (('controller', 'while tracking'),), ()),
    Topic(interface.REFERENCE, 'std_msgs/msg/Float64',
          'data = a setpoint for x1 (`reference: topic`; it passes the fourth-order filter)',
          'default', 'as a user sends them (`nftsmc setpoint`, `ros2 topic pub`, the '
          'dashboard)', (), (('controller', ''),)),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', 'sim time of sample k', 'lockstep',
          'one per sample (lockstep only)', (('plant', 'lockstep'),), ()),
    Topic(interface.CONFIG, 'std_msgs/msg/String',
          'JSON `{"node": name, "parameters": {...}, "applies_from": stamp}`: the node\'s '
          "whole parameter set (the controller takes the observer's); `applies_from` null "
          'at start and when a change is accepted, then the stamp of the first sample '
          'computed with it', 'latched',
          'at start, when a change is accepted and with the first sample computed with it',
          tuple((node, '') for node in LOOP_NODES),
          (('controller', "the observer's parameters"),)),
    Topic(interface.PLANT_STATUS, 'std_msgs/msg/String',
          'JSON `{"state": "running" \\| "safe" \\| "paused" \\| "ended", ...}`: running at '
          'start, and with reason `run starts`, the run\'s `run` id and `first_stamp` at its '
          'first sample, or `resumed` (and `first_stamp`) after a pause; safe = no command '
          'for `command_timeout` periods (reason `no command`, with `silent_ms`) or a '
          'controller not active (reason `controller inactive`), `safe_command` applied '
          '(with `t`, `u`); paused = the plant deactivated (`t`, `last_stamp`); ended carries '
          'the counts of commands dropped (`drop_rate`) and refused (`command_max_age`, '
          'frame), of the states the run published (`samples`) and of those not answered '
          'before the next (`unanswered`), and the plant\'s timing with `timing_stats`',
          'latched', 'on each change',
          (('plant', ''),), (('observer', 'realtime'), ('controller', 'realtime'))),
    Topic(interface.LIFECYCLE, 'std_msgs/msg/String',
          'JSON `{"node": kind, "name": ..., "state": ..., "transition": ..., "stamp": ns}`: '
          'the state a managed node reached (unconfigured, inactive, active, finalized) and '
          'its ROS time then; after a failed configure `refused_transition` and `refused` '
          '(the reason); observer and controller add `links`, `{topic: readers its writer '
          'matched}` of their loop outputs', 'latched',
          'at start, at each transition and (`transition` null) when `links` change',
          tuple((node, '') for node in LOOP_NODES),
          (('plant', 'starts once observer and controller are active and their `links` '
            'reach every reader; realtime: the safe command when the controller is not'),
           ('controller', "the observer's"))),
    Topic('<node>/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
          "rcl's own event of each transition (volatile: the state is `lifecycle`'s)",
          'default', 'at each transition', tuple((node, '') for node in LOOP_NODES), ()),
    Topic(DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray',
          "one DiagnosticStatus `<node>: loop`: the second's samples, rate, period, the "
          'faults counted (late, unanswered, refused, ...), a fallback or safe command, '
          'level and message', 'default', 'once a second per node',
          tuple((node, '') for node in LOOP_NODES), ()),
)

_SLOTS = {'geometry_msgs/msg/Vector3Stamped': ('vector.x', 'vector.y', 'vector.z'),
          'geometry_msgs/msg/TwistStamped': ('linear.x', 'linear.y', 'linear.z',
                                             'angular.x', 'angular.y', 'angular.z')}


def field_text(topic):
    """The fields column: from interface.FIELDS for the stamped topics.

    Parameters
    ----------
    topic : Topic
        The topic.

    Returns
    -------
    str
        ``topic.fields`` where given, else each slot with what it carries.
    """
    if topic.fields is not None:
        return topic.fields
    names = interface.FIELDS[topic.name][1]
    return ', '.join(f'{slot} = {FIELD_DOCS[name]}'
                     for slot, name in zip(_SLOTS[topic.type], names) if name)


def _abbreviation(profile):
    reliability = {ReliabilityPolicy.RELIABLE: 'R', ReliabilityPolicy.BEST_EFFORT: 'BE'}
    durability = {DurabilityPolicy.VOLATILE: 'V', DurabilityPolicy.TRANSIENT_LOCAL: 'TL'}
    return (f'{reliability[profile.reliability]}/{durability[profile.durability]}/'
            f'{profile.depth}')


def qos_text(topic):
    """The QoS column: the readers' profiles, realtime / lockstep.

    Parameters
    ----------
    topic : Topic
        The topic.

    Returns
    -------
    str
        Reliability/durability/depth, e.g. ``R/TL/1 (latched)``.
    """
    if topic.qos == 'latched':
        return f'{_abbreviation(qos.CONFIG_QOS)} (latched)'
    if topic.qos == 'default':
        return _abbreviation(QoSProfile(depth=10))      # what an int depth gives
    lockstep = _abbreviation(qos.loop_qos('lockstep'))
    if topic.qos == 'lockstep':
        return f'— / {lockstep}'
    return f"{_abbreviation(qos.loop_qos('realtime'))} / {lockstep}"
