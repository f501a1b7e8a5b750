"""Sending the controller a setpoint on its ``reference`` topic (std_msgs/Float64, the ROS
default QoS: what ``ros2 topic pub`` offers)."""
import time

from rclpy.duration import Duration

from nftsmc_ros import interface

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
        while not self._controller_matched():
            if time.monotonic() > deadline:
                raise ConnectionError(f'{self.remote} does not read {self.topic} (not '
                                      f'within {self.timeout:g} s)')
            self.executor.spin_once(timeout_sec=0.05)      # discovery goes on meanwhile
        self.publisher.publish(interface.Float64(data=float(value)))
        if not self.publisher.wait_for_all_acked(Duration(seconds=self.timeout)):
            raise ConnectionError(f'the reader of {self.topic} did not take the setpoint '
                                  f'within {self.timeout:g} s')
        return f'{self.topic}: setpoint {value:g} taken by {self.remote}'

    def _controller_matched(self):
        """The remote's reader is in the graph and every reader there is matched (a
        recorder may match first: a setpoint sent then would miss the controller)."""
        readers = self.node.get_subscriptions_info_by_topic(self.topic)
        ours = any(f'{r.node_namespace.rstrip("/")}/{r.node_name}' == self.remote
                   for r in readers)
        return ours and self.publisher.get_subscription_count() >= len(readers)
