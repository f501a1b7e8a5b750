"""ROS parameters declared from the core schema, validated as a whole, applied atomically.

Each node declares the specs of :func:`nftsmc_core.params.specs_for` with a
ParameterDescriptor (description with the paper's symbol and equation, range,
read-only).  A set request — one parameter, several, or
``set_parameters_atomically`` — is checked by the core's ``validate`` on the
node's whole candidate set, so cross-field rules (p0 < q0) and open bounds
(1/2 < η < 1) hold; a rejected request returns its reason and changes nothing.
Accepted values become the node's new frozen mapping, read by the mathematics
from the next sample on, and the whole set is published on ``config``.
"""
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from nftsmc_core import params as schema

from . import interface as io

__all__ = ['LiveParameters', 'descriptor_for']

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
          tuple: ParameterType.PARAMETER_DOUBLE_ARRAY}
_INT_LIMIT = 2 ** 62


def descriptor_for(spec):
    """The ParameterDescriptor of one schema entry."""
    paper = ', '.join(x for x in (spec.symbol, spec.equation) if x)
    descriptor = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind],
        description=spec.description + (f' [{paper}]' if paper else ''),
        additional_constraints=f'range: {spec.range_text()}', read_only=spec.read_only)
    low = -float('inf') if spec.low is None else spec.low
    high = float('inf') if spec.high is None else spec.high
    if spec.kind is float and (spec.low is not None or spec.high is not None):
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                              to_value=float(high), step=0.0)]
    elif spec.kind is int:
        descriptor.integer_range = [IntegerRange(
            from_value=int(max(low, -_INT_LIMIT)), to_value=int(min(high, _INT_LIMIT)), step=1)]
    return descriptor


def _value(parameter_value):
    # ROS hands double arrays over as array.array('d'); the schema wants a tuple.
    return tuple(parameter_value) if not isinstance(parameter_value, (str, bool, int, float)) \
        else parameter_value


class LiveParameters:
    """The schema parameters of one node, kept valid.

    ``values`` is the current frozen mapping.  ``on_change(values)`` callbacks
    run after every accepted change (e.g. to hand the mapping to the
    observer or controller objects).
    """

    def __init__(self, node, node_kind, overrides=None):
        self._node = node
        self._kind = node_kind
        self._callbacks = []
        specs = schema.specs_for(node_kind)
        defaults = dict(overrides or {})
        for spec in specs:
            default = defaults.get(spec.name, spec.default)
            node.declare_parameter(spec.name, list(default) if spec.kind is tuple else default,
                                   descriptor_for(spec))
        initial = {spec.name: _value(node.get_parameter(spec.name).value) for spec in specs}
        try:
            self.values = schema.validate(initial, node=node_kind)
        except ValueError as exc:
            raise ValueError(f'invalid startup parameters: {exc}') from None
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)
        self._config = node.create_publisher(io.String, io.CONFIG, io.CONFIG_QOS)
        self._config.publish(io.config_message(node_kind, self.values))

    def on_change(self, callback):
        """Register ``callback(values)``, called after each accepted change."""
        self._callbacks.append(callback)

    def _candidate(self, parameters):
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in candidate:
                candidate[parameter.name] = _value(parameter.value)
        return candidate

    def _check(self, parameters):
        try:
            schema.validate(self._candidate(parameters), node=self._kind)
        except (ValueError, KeyError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        self.values = schema.validate(self._candidate(parameters), node=self._kind)
        changed = ', '.join(f'{p.name}={_value(p.value)}' for p in parameters
                            if p.name in self.values)
        if changed:
            self._node.get_logger().info(f'parameters changed: {changed}')
        self._config.publish(io.config_message(self._kind, self.values))
        for callback in self._callbacks:
            callback(self.values)
