"""Where DDS discovers and which transport the loop's messages take, set before ``rclpy.init``.

With nothing chosen by the user, every process of the product (nodes, ``nftsmc`` tools, the
dashboard) runs Fast DDS on the profile ``fastdds_loopback.xml``: UDPv4 on the loopback
interface, with localhost as initial peer, and no shared-memory transport.  Discovery and
traffic stay on this host, as with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, but that
range makes rmw_fastrtps add Fast DDS's shared-memory transport, which opens the port of each
new participant (a ``ros2`` command, the daemon) with a health check that sleeps 333 ms
(its 1 s timeout / 3) inside the receive path: every loop stream stopped for it
(docs/reliability.md, "Transport").  The range ``SYSTEM_DEFAULT`` leaves the transports
to the profile.

A user who set the range, a Fast DDS profile or the built-in transports, or who runs another
RMW, keeps that choice; only a missing range is then set to ``LOCALHOST``, as before.
This module imports no ROS package.
"""
import os
import shlex

__all__ = ['PROFILE', 'USER_CHOICES', 'discovery_settings']

PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'fastdds_loopback.xml')
# variables with which a user configures discovery or Fast DDS's transports
USER_CHOICES = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                'FASTDDS_DEFAULT_PROFILES_FILE', 'FASTDDS_BUILTIN_TRANSPORTS')


def discovery_settings(environ):
    """The variables to add to ``environ`` (a mapping) before a participant is made.

    Parameters
    ----------
    environ : mapping
        The environment the process will have (``os.environ`` or a child's).

    Returns
    -------
    dict
        Empty if the user chose the range; ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` if they
        chose a Fast DDS profile or transports, or another RMW; else the range
        ``SYSTEM_DEFAULT`` and the loopback profile.
    """
    if environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        return {}
    rmw = environ.get('RMW_IMPLEMENTATION') or 'rmw_fastrtps_cpp'
    if rmw != 'rmw_fastrtps_cpp' or any(environ.get(name) for name in USER_CHOICES):
        return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    return {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
            'FASTRTPS_DEFAULT_PROFILES_FILE': PROFILE}


def main(environ=None):
    """``python3 -m nftsmc_ros.discovery``: the settings as ``export`` lines, for a shell
    (``eval "$(python3 -m nftsmc_ros.discovery)"``) whose ros2 tools should match the nodes."""
    for name, value in discovery_settings(os.environ if environ is None else environ).items():
        print(f'export {name}={shlex.quote(value)}')


if __name__ == '__main__':
    main()
