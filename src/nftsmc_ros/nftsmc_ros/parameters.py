"""ROS parameters declared from the core schema, validated as a whole, applied atomically.

Each node declares the specs of :func:`nftsmc_core.params.specs_for` with a
ParameterDescriptor (description with the paper's symbol and equation, range,
read-only).  A set request — one parameter, several, or
``set_parameters_atomically`` — is checked by the core's ``validate`` on the
node's whole candidate set, so cross-field rules (p0 < q0) and open bounds
(1/2 < η < 1) hold; a rejected request returns its reason and changes nothing.
Accepted values become the node's new frozen mapping, read by the mathematics
from the next sample on.  The whole set is published on ``config`` at once (the controller
follows a change of the observer's gains from it), and again with that next sample, stamped
with it (:meth:`LiveParameters.applied`).
"""
from types import MappingProxyType

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterValueException, ParameterNotDeclaredException
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService

from nftsmc_core import params as schema

from . import interface, qos

__all__ = ['LiveParameters', 'descriptor_for', 'SafeParameterService']

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
          tuple: ParameterType.PARAMETER_DOUBLE_ARRAY}
_INT_LIMIT = 2 ** 62


def descriptor_for(spec):
    """The ParameterDescriptor of one schema entry.

    Parameters
    ----------
    spec : ParamSpec
        The entry (:class:`nftsmc_core.params.ParamSpec`).

    Returns
    -------
    rcl_interfaces.msg.ParameterDescriptor
        Its type, description with the paper's symbol and equation, range (a floating-point
        range for a bounded float, an integer range for an int) and read-only flag.
    """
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

    ``on_change(values)`` callbacks run after every accepted change (e.g. to hand the
    mapping to the observer or controller objects).  The set is published on ``config`` at
    start and after each change, and again when the node has computed its first sample with
    the change: the node calls :meth:`applied` with that sample's stamp, so a recording
    places the change at the sample it took effect, not where a lagging reader saw it.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that declares the parameters.
    node_kind : {'plant', 'observer', 'controller'}
        Which specs it declares (:func:`nftsmc_core.params.specs_for`).
    overrides : dict, optional
        {name: value} declared as the default instead of the schema's; None by default.

    Attributes
    ----------
    values : nftsmc_core.params.Parameters or types.MappingProxyType
        The current frozen set: validated (Parameters) once :meth:`load` succeeded, until
        then the declared values as they are.
    loaded : bool
        :meth:`load` succeeded: the values are valid, changes are checked as a whole.
    pending : bool
        A change was accepted whose :meth:`applied` is due.
    """

    def __init__(self, node, node_kind, overrides=None):
        self._node = node
        self._kind = node_kind
        self._callbacks = []
        self._set_callbacks = []
        self._specs = schema.specs_for(node_kind)
        defaults = dict(overrides or {})
        self._refused = {}           # name -> why its start value was refused, until set
        for spec in self._specs:
            default = defaults.get(spec.name, spec.default)
            try:
                node.declare_parameter(spec.name, list(default) if spec.kind is tuple else
                                       default, descriptor_for(spec))
            except InvalidParameterValueException as exc:
                # beyond the descriptor's range: the schema's default stands in, and
                # configure fails with this until the parameter is set to a valid value
                self._refused[spec.name] = str(exc).replace(
                    'Invalid parameter value', spec.name, 1)
                node.declare_parameter(spec.name, list(spec.default) if spec.kind is tuple
                                       else spec.default, descriptor_for(spec),
                                       ignore_override=True)
        self.values = MappingProxyType(self._declared())
        self.loaded = False
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)
        self._config = node.create_publisher(interface.String, interface.CONFIG,
                                             qos.CONFIG_QOS)
        self.pending = False         # a change accepted, its config not yet published

    def _declared(self):
        return {spec.name: _value(self._node.get_parameter(spec.name).value)
                for spec in self._specs}

    def load(self):
        """Validate the declared values as a whole (a node's configure) and publish them.

        Raises
        ------
        ValueError
            If they do not validate; the values stay as declared.
        """
        if self._refused:
            raise ValueError('invalid startup parameters: ' + '; '.join(self._refused.values()))
        try:
            self.values = schema.validate(self._declared(), node=self._kind)
        except ValueError as exc:
            raise ValueError(f'invalid startup parameters: {exc}') from None
        self.loaded = True
        self._config.publish(interface.config_message(self._kind, self.values))

    def unload(self):
        """Forget the change callbacks (a node's cleanup): the next configure loads again."""
        self.loaded = False
        self._callbacks = []
        self._set_callbacks = []
        self.pending = False

    def on_change(self, *callbacks):
        """Register each ``callback(values)``, called in this order after each accepted
        change.

        Parameters
        ----------
        *callbacks : callable
            ``callback(values)``, with the new frozen mapping.
        """
        self._callbacks.extend(callbacks)

    def on_set(self, callback):
        """Register ``callback(parameters)``, called after each accepted set, after the
        ``on_change`` callbacks, with the rclpy Parameters set (a set to the same value too).

        Parameters
        ----------
        callback : callable
            ``callback(parameters)``.
        """
        self._set_callbacks.append(callback)

    def _candidate(self, parameters):
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in candidate:
                candidate[parameter.name] = _value(parameter.value)
        return candidate

    def _check(self, parameters):
        # rclpy lets a parameter named '' through to this callback as if declared
        if any(p.name == 'use_sim_time' for p in parameters):
            # the clock every sample is timed on: switching it mid-run would reset no node
            # but break each one's intervals (a node is started with the clock it runs on)
            return SetParametersResult(successful=False, reason='use_sim_time is fixed at '
                                       'start: restart the node with the clock it should use')
        undeclared = [p.name for p in parameters if not self._node.has_parameter(p.name)]
        if undeclared:
            return SetParametersResult(successful=False, reason='undeclared parameter(s): '
                                       + ', '.join(repr(name) for name in undeclared))
        if not self.loaded:       # unconfigured: configure validates the whole set
            return SetParametersResult(successful=True)
        try:
            schema.validate(self._candidate(parameters), node=self._kind)
        except (ValueError, KeyError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        for parameter in parameters:
            self._refused.pop(parameter.name, None)
        if not self.loaded:
            self.values = MappingProxyType(self._declared())
            return
        self.values = schema.validate(self._candidate(parameters), node=self._kind)
        changed = ', '.join(f'{p.name}={_value(p.value)}' for p in parameters
                            if p.name in self.values)
        if changed:
            self._node.get_logger().info(f'parameters changed: {changed}')
        self._config.publish(interface.config_message(self._kind, self.values))
        self.pending = True
        for callback in self._callbacks:
            callback(self.values)
        for callback in self._set_callbacks:
            callback(parameters)

    def applied(self, stamp_ns):
        """A sample computed, stamped ``stamp_ns``: if it is the first with a change
        accepted since the last config, publish the values applying from it.

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp, in nanoseconds.
        """
        if not self.pending:
            return
        self.pending = False
        self._config.publish(interface.config_message(self._kind, self.values,
                                                      applies_from=stamp_ns))


class SafeParameterService(ParameterService):
    """rclpy's parameter services, but a set request is always answered, never fatal.

    rclpy Jazzy's ``ParameterService._set_parameters_callback`` and
    ``_set_parameters_atomically_callback`` convert the request with
    ``Parameter.from_parameter_msg`` outside their ``try``: a value of an unknown type
    code makes ``Parameter.Type(value=...)`` raise ValueError there, which escapes the
    service callback into the executor and ends the node (tests/ros/test_parameters.py
    shows it).  No public hook runs before that conversion: the callbacks of
    ``Node.add_pre_set_parameters_callback``, ``add_on_set_parameters_callback`` and
    ``add_post_set_parameters_callback`` are called from ``Node.set_parameters_atomically``
    with parameters already converted.  So this adapter overrides those two service
    callbacks: a parameter that cannot be converted gets ``successful=False`` with the
    reason, an undeclared name is refused by name (the reason of rclpy's
    ``ParameterNotDeclaredException`` there lists none), and any other exception of the
    set becomes a refusal with its reason.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose parameters it serves.  Nodes are created with
        ``start_parameter_services=False`` and start this instead.
    """

    def _set_parameters_callback(self, request, response):
        node = self._get_node()
        for message in request.parameters:        # each on its own, as rclpy's
            parameter, reason = _convert(message)
            if parameter is None:
                response.results.append(SetParametersResult(successful=False, reason=reason))
                continue
            response.results.append(_set_atomically(node, [parameter]))
        return response

    def _set_parameters_atomically_callback(self, request, response):
        node = self._get_node()
        parameters = []
        for message in request.parameters:
            parameter, reason = _convert(message)
            if parameter is None:
                response.result = SetParametersResult(successful=False, reason=reason)
                return response
            parameters.append(parameter)
        response.result = _set_atomically(node, parameters)
        return response


def _convert(message):
    try:
        return Parameter.from_parameter_msg(message), ''
    except (ValueError, TypeError) as exc:
        return None, f'parameter {message.name!r}: malformed value ({exc})'


def _set_atomically(node, parameters):
    try:
        return node.set_parameters_atomically(parameters)
    except ParameterNotDeclaredException:
        names = ', '.join(repr(p.name) for p in parameters if not node.has_parameter(p.name))
        return SetParametersResult(successful=False, reason=f'undeclared parameter(s): {names}')
    except Exception as exc:     # a remote request must not end the node: say why instead
        return SetParametersResult(successful=False, reason=f'{type(exc).__name__}: {exc}')
