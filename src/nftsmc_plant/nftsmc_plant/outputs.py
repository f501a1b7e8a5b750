"""The plant's outputs of each sample: ``state``, and ``disturbance`` (the true lumped d, the
u held and the model time, for judging the estimate).  Serialized (nftsmc_ros.interface
.encode): no message objects per sample."""
from nftsmc_ros import interface, qos

__all__ = ['SampleOutputs']


class SampleOutputs:
    """The state and disturbance writers of a plant node.

    In realtime the truth goes out only while something reads it, as the controller's bare
    command; lockstep sends it always (its writers are transient-local: a reader that comes
    later gets it).

    Parameters
    ----------
    node : rclpy.node.Node
        The plant node.
    model : nftsmc_core.plants.Plant
        The plant's model (its d; the scalar twin on floats where there is one).
    profile : rclpy.qos.QoSProfile
        The writers' profile.
    always : bool
        Send the truth whether read or not (lockstep).
    """

    def __init__(self, node, model, profile, always):
        self.state = node.create_publisher(interface.Vector3Stamped, interface.STATE, profile)
        self.disturbance_readers = qos.ReaderCount(
            node, interface.Vector3Stamped, interface.DISTURBANCE, profile)
        self.disturbance = self.disturbance_readers.publisher
        self.d = (model.scalar or model).d
        self.always = always

    def publish(self, run, stamp_ns):
        """The run's x as the state stamped ``stamp_ns``, with the true d and u held at it.

        Parameters
        ----------
        run : nftsmc_plant.run.PlantRun
            The run, at the sample.
        stamp_ns : int
            The sample's stamp.
        """
        self.state.publish(interface.encode(interface.STATE, stamp_ns, run.x))
        if self.disturbance_readers.count or self.always:
            self.disturbance.publish(interface.encode(
                interface.DISTURBANCE, stamp_ns, (self.d(run.t, run.x, run.u), run.u, run.t)))
