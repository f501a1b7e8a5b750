"""Sending the controller a setpoint on its ``reference`` topic (std_msgs/Float64, the ROS
default QoS: what ``ros2 topic pub`` offers)."""
import time

from rclpy.duration import Duration

from nftsmc_ros import interface, qos

from .parameters import RemoteTool

__all__ = ['SetpointTool']


class SetpointTool(RemoteTool):
    """A publisher on ``<the remote's namespace>/reference``; ``timeout`` s for the
    controller's reader to match and to take the message."""

    def __init__(self, remote, timeout, context=None):
        super().__init__(remote, timeout, context, prefix='nftsmc_setpoint')
        namespace = self.remote.rsplit('/', 1)[0]
        self.topic = f'{namespace}/{interface.REFERENCE}'
        self.publisher = self.node.create_publisher(interface.Float64, self.topic, 10)

    def send(self, value):
        """Publish ``value`` once the remote's reader matched and wait until every reader
        took it; returns the line to print.

        Raises
        ------
        ConnectionError
            If the remote's reader did not match, or a reader did not take it, within the
            timeout.
        """
        deadline = time.monotonic() + self.timeout
        while not qos.read_by(self.node, self.publisher, self.remote):
            if time.monotonic() > deadline:
                raise ConnectionError(f'{self.remote} does not read {self.topic} (not '
                                      f'within {self.timeout:g} s)')
            self.executor.spin_once(timeout_sec=0.05)      # discovery goes on meanwhile
        self.publisher.publish(interface.Float64(data=float(value)))
        if not self.publisher.wait_for_all_acked(Duration(seconds=self.timeout)):
            raise ConnectionError(f'the reader of {self.topic} did not take the setpoint '
                                  f'within {self.timeout:g} s')
        return f'{self.topic}: setpoint {value:g} taken by {self.remote}'
