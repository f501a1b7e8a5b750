"""The topic contract of the stack: names, message types, field mapping, QoS.

Only std_msgs and geometry_msgs types cross the loop (plus rosgraph_msgs/Clock
on /clock in lockstep, which is how ROS distributes sim time).  Every output
except the bare ``command`` carries the stamp of the state sample it was
computed from.

| topic         | type                         | fields                                                   |
|---------------|------------------------------|----------------------------------------------------------|
| `state`       | geometry_msgs/Vector3Stamped | vector.x, .y, .z = x1, x2, x3                            |
| `disturbance` | geometry_msgs/Vector3Stamped | vector.x = true lumped d, .y = u held at the sample      |
| `estimate`    | geometry_msgs/TwistStamped   | linear.x = d̂_f, linear.y = d̂_f', linear.z = d̂ (raw),   |
|               |                              | angular.x = s_o, angular.y = z                           |
| `command`     | std_msgs/Float64             | data = u                                                 |
| `diagnostics` | geometry_msgs/TwistStamped   | linear.x = u, linear.y = u̇, linear.z = s,                |
|               |                              | angular.x = σ, angular.y = w, angular.z = flags          |
"""
from dataclasses import dataclass
import math

from geometry_msgs.msg import TwistStamped, Vector3Stamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

__all__ = ['STATE', 'DISTURBANCE', 'ESTIMATE', 'COMMAND', 'DIAGNOSTICS', 'FRAME_ID', 'loop_qos',
           'FLAG_SATURATED', 'FLAG_HELD', 'FLAG_NO_ESTIMATE', 'stamp_ns', 'set_stamp',
           'state_message', 'read_state', 'disturbance_message', 'estimate_message',
           'read_estimate', 'diagnostics_message', 'read_diagnostics', 'command_message',
           'Estimate', 'Diagnostics']

STATE, DISTURBANCE, ESTIMATE = 'state', 'disturbance', 'estimate'
COMMAND, DIAGNOSTICS = 'command', 'diagnostics'
FRAME_ID = 'nftsmc_state'     # header.frame_id of every stamped output

# Diagnostics flags (angular.z, a small integer stored as a double).
FLAG_SATURATED = 1      # |u| was clipped to u_max
FLAG_HELD = 2           # the law gave a non-finite u; u_(k-1) was held
FLAG_NO_ESTIMATE = 4    # the law ran with d̂ ≡ 0



def loop_qos(mode):
    """QoS of every loop topic.

    realtime: reliable, volatile, keep-last 10 (the nodes act on the freshest sample).
    lockstep: reliable, transient-local, keep-last 100, so a reader that matches a
    little after the plant's first sample (a monitor, a recorder) still gets it.
    """
    if mode == 'lockstep':
        return QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def stamp_ns(msg):
    """header.stamp of a stamped message as integer nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def set_stamp(msg, ns):
    """Set header.stamp from integer nanoseconds and the stack's frame id; returns ``msg``."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns), 1_000_000_000)
    msg.header.frame_id = FRAME_ID
    return msg


def _finite(*values):
    return all(math.isfinite(v) for v in values)


def state_message(ns, x):
    msg = set_stamp(Vector3Stamped(), ns)
    msg.vector.x, msg.vector.y, msg.vector.z = (float(v) for v in x)
    return msg


def read_state(msg):
    """(x1, x2, x3) of a state message, or None if any value is NaN/Inf."""
    x = (msg.vector.x, msg.vector.y, msg.vector.z)
    return x if _finite(*x) else None


def disturbance_message(ns, d, u):
    msg = set_stamp(Vector3Stamped(), ns)
    msg.vector.x, msg.vector.y = float(d), float(u)
    return msg


@dataclass(frozen=True)
class Estimate:
    d_hat_f: float
    d_hat_f_dot: float
    d_hat: float
    s_o: float
    z: float


def estimate_message(ns, estimate, z):
    msg = set_stamp(TwistStamped(), ns)
    msg.twist.linear.x = float(estimate.d_hat_f)
    msg.twist.linear.y = float(estimate.d_hat_f_dot)
    msg.twist.linear.z = float(estimate.d_hat)
    msg.twist.angular.x = float(estimate.s_o)
    msg.twist.angular.y = float(z)
    return msg


def read_estimate(msg):
    """:class:`Estimate` of an estimate message, or None if d̂_f or d̂_f' is NaN/Inf."""
    lin, ang = msg.twist.linear, msg.twist.angular
    if not _finite(lin.x, lin.y):
        return None
    return Estimate(lin.x, lin.y, lin.z, ang.x, ang.y)


@dataclass(frozen=True)
class Diagnostics:
    u: float
    u_dot: float
    s: float
    sigma: float
    w: float
    flags: int


def diagnostics_message(ns, control, flags):
    msg = set_stamp(TwistStamped(), ns)
    msg.twist.linear.x = float(control.u)
    msg.twist.linear.y = float(control.u_dot)
    msg.twist.linear.z = float(control.s)
    msg.twist.angular.x = float(control.sigma)
    msg.twist.angular.y = float(control.w)
    msg.twist.angular.z = float(flags)
    return msg


def read_diagnostics(msg):
    """:class:`Diagnostics` of a diagnostics message, or None if u is NaN/Inf."""
    lin, ang = msg.twist.linear, msg.twist.angular
    if not _finite(lin.x):
        return None
    return Diagnostics(lin.x, lin.y, lin.z, ang.x, ang.y,
                       int(ang.z) if math.isfinite(ang.z) else 0)


def command_message(u):
    return Float64(data=float(u))
