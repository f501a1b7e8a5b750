"""Base of the observer and controller nodes: what both do with a stream of state samples."""
from rclpy.node import Node

from nftsmc_core.plants import load_plant

from . import interface as io
from .loss import InjectedLoss
from .parameters import LiveParameters, SafeParameterService
from .sampling import SampleClock

__all__ = ['SampledNode']


class SampledNode(Node):
    """Schema parameters, loop QoS, nominal model, sample clock, injected loss and the core.

    ``core_class(plant, params)`` builds the nftsmc_core object (TSMObserver or
    Controller) as ``self.core``; accepted parameter changes reach it, and the clock,
    from the next sample on.  ``exit_status`` stays None: the node runs until stopped.
    """

    def __init__(self, kind, core_class):
        super().__init__(kind, start_parameter_services=False)
        self.parameter_service = SafeParameterService(self)
        self.exit_status = None
        self.params = LiveParameters(self, kind)
        p = self.params.values
        self.qos = io.node_qos(p)
        self.publisher_qos = io.node_qos(p, publisher=True)
        self.loss = InjectedLoss(p['drop_rate'])
        self.core = core_class(load_plant(p['model']), p)
        self.clock = SampleClock(p['mode'], p['rate_hz'], p['max_interval'],
                                 p['restart_after'], p.get('max_state_age', 0.0))
        self.params.on_change(self._apply_parameters)

    def _apply_parameters(self, values):
        self.core.params = values
        self.clock.max_interval = values['max_interval']
        self.clock.restart_after = values['restart_after']
        self.clock.max_age = values.get('max_state_age', 0.0)   # the controller's only
        self.loss.rate = values['drop_rate']
