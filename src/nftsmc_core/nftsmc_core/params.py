"""One parameter schema for the core, the ROS nodes and the docs.

Each :class:`ParamSpec` names a parameter once: type, default (Example 1 of the
paper), the paper's symbol and equation (or the section of docs/theory.md that
derives it), the admissible range, whether a change needs a restart and which
core object's mathematics reads it.  The offline simulator validates overrides
with :func:`validate`, the ROS nodes build their ParameterDescriptors and
set-parameter validation from the same specs, and the README table is printed
by :func:`markdown_table`.

A parameter set is validated once, by :func:`validate`, into a frozen
:class:`Parameters`, which every component takes: the observer
(:class:`~nftsmc_core.observer.TSMObserver`) and the controller
(:class:`~nftsmc_core.controller.Controller`) read only their own part of it,
:data:`OBSERVER_PARAMS` and :data:`CONTROLLER_PARAMS` (:meth:`Parameters.part`), cut when it
was validated; the others (rates, transport, QoS, timeouts, fault injection) belong to the
loop around them.
"""
from collections.abc import Mapping
from dataclasses import dataclass
import math
from types import MappingProxyType

from .reference import REFERENCES

__all__ = [
    'ParamSpec', 'Parameters', 'SCHEMA', 'EXAMPLE_PARAMS', 'LAWS', 'DERIVATIVE_MODES',
    'COMPONENTS', 'OBSERVER_PARAMS', 'CONTROLLER_PARAMS', 'REFERENCE_PARAMS', 'defaults', 'for_example',
    'validate', 'coerce',
    'markdown_table', 'specs_for', 'component_params', 'observer_params',
    'controller_params', 'check_component',
]

LAWS = ('nftsmc', 'ftsmc', 'pole_placement', 'smc')
DERIVATIVE_MODES = ('analytic', 'delayed')
#: The core objects that take parameters of their own: ParamSpec.component.
COMPONENTS = ('observer', 'controller', 'reference')
#: The node each component runs in.
_COMPONENT_NODE = {'observer': 'observer', 'controller': 'controller', 'reference': 'controller'}


@dataclass(frozen=True)
class ParamSpec:
    """Declaration of one tunable parameter.

    Parameters
    ----------
    name : str
        The parameter's name.
    default : object
        The default value (Example 1 of the paper); its type is the parameter's, a tuple of
        floats for a fixed-length float array.
    description : str
        What the parameter means.
    symbol : str, optional
        The paper's symbol; '' by default.
    equation : str, optional
        The paper's equation, or the section of docs/theory.md that derives it; '' by default.
    nodes : tuple of str, optional
        The nodes that declare the parameter (plant, observer, controller); ('controller',)
        by default.
    low, high : float or None, optional
        Bound the value (each item of an array); None, the default: no bound.
    low_open, high_open : bool, optional
        Make a bound strict; False by default.
    choices : tuple of str, optional
        The admissible values of a string parameter; () by default: any non-empty string.
    length : int or None, optional
        Set for fixed-length float arrays; None by default.
    read_only : bool, optional
        True if a change needs a restart (a read-only ROS parameter); False by default.
    component : {'observer', 'controller', ''}, optional
        The core object whose mathematics reads it: 'observer' (TSMObserver, Eqs. 13-15 and
        the filter), 'controller' (Controller, the law), 'reference' (the r(t) the law
        tracks, nftsmc_core.reference) or '', the default (the loop around them: rates,
        transport, timeouts, the plant).

    Raises
    ------
    TypeError
        If ``nodes`` is not a tuple.
    ValueError
        If ``component`` is set but is not one of :data:`COMPONENTS` or runs in none of
        ``nodes``.
    """

    name: str
    default: object
    description: str
    symbol: str = ''
    equation: str = ''
    nodes: tuple = ('controller',)
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    length: int | None = None
    read_only: bool = False
    component: str = ''

    def __post_init__(self):
        if not isinstance(self.nodes, tuple):
            raise TypeError(f'{self.name}: nodes must be a tuple of node names')
        if self.component and (self.component not in COMPONENTS
                               or _COMPONENT_NODE[self.component] not in self.nodes):
            raise ValueError(f'{self.name}: component {self.component!r} must be one of '
                             f'{", ".join(COMPONENTS)} and among its nodes')

    @property
    def kind(self):
        """Python type of the value: float, int, bool, str or tuple (float array)."""
        return tuple if self.length else type(self.default)

    def range_text(self):
        """Human-readable admissible range, e.g. ``(0.5, 1)`` or ``> 0``.

        Returns
        -------
        str
            The choices, 'true, false', 'non-empty string', an interval, a one-sided bound or
            'any'.
        """
        if self.choices:
            return ', '.join(self.choices)
        if self.kind is bool:
            return 'true, false'
        if self.kind is str:
            return 'non-empty string'
        if self.low is not None and self.high is not None:
            return ('(' if self.low_open else '[') + f'{self.low:g}, {self.high:g}' + (
                ')' if self.high_open else ']')
        if self.low is not None:
            return ('> ' if self.low_open else '>= ') + f'{self.low:g}'
        if self.high is not None:
            return ('< ' if self.high_open else '<= ') + f'{self.high:g}'
        return 'any'

    def check(self, value):
        """Return ``None`` if ``value`` is admissible, else the reason it is not.

        Parameters
        ----------
        value : object
            A value of the parameter's type (:func:`coerce`).

        Returns
        -------
        str or None
            The reason (a wrong length, not one of the choices, an empty string, not finite,
            outside the range), or None.  A bool is always admissible.
        """
        if self.kind is bool:
            return None
        if self.kind is tuple:
            if len(value) != self.length:
                return f'{self.name} needs {self.length} values, got {len(value)}'
            items = value
        elif self.kind is str:
            if not self.choices:
                return None if value else f'{self.name} must not be empty'
            if value not in self.choices:
                return f'{self.name} must be one of {", ".join(self.choices)}, got {value!r}'
            return None
        else:
            items = (value,)
        for v in items:
            if not math.isfinite(v):
                return f'{self.name} must be a finite number, got {v!r}'
            if self.low is not None and (v <= self.low if self.low_open else v < self.low):
                return f'{self.name} = {v:g} is outside {self.range_text()}'
            if self.high is not None and (v >= self.high if self.high_open else v > self.high):
                return f'{self.name} = {v:g} is outside {self.range_text()}'
        return None


PLANT, OBSERVER, CONTROLLER = ('plant',), ('observer',), ('controller',)
ALL_NODES = PLANT + OBSERVER + CONTROLLER


def _gain(name, default, description, symbol, equation, nodes=('controller',), **kw):
    """A strictly positive real gain (arguments as :class:`ParamSpec`'s)."""
    return ParamSpec(name, float(default), description, symbol, equation, nodes,
                     low=0.0, low_open=True, **kw)


SCHEMA = (
    # --- TSM disturbance observer, Eqs. 13-15 -------------------------------
    _gain('k', 2, 'observer linear gain', 'k', 'Eq. 14', OBSERVER, component='observer'),
    _gain('beta', 1, 'observer switching gain, should bound |d|', 'β', 'Eq. 14', OBSERVER,
          component='observer'),
    _gain('epsilon', 1, 'observer terminal gain', 'ε', 'Eq. 14', OBSERVER, component='observer'),
    ParamSpec('p0', 3, 'observer terminal exponent numerator (any positive integer: sig() '
              'needs no odd p0, q0)', 'p0', 'Eq. 14', OBSERVER,
              low=1, component='observer'),
    ParamSpec('q0', 5, 'observer terminal exponent denominator (p0 < q0)', 'q0', 'Eq. 14',
              OBSERVER, low=1, component='observer'),
    _gain('tau_d', 0.01, 'time constant of the low-pass filtered estimate (at least one sample '
          'period: the filter is explicit Euler)', 'τ_d', 'theory §2', OBSERVER,
          component='observer'),
    ParamSpec('phi_o', 0.0, 'observer boundary layer: 0 = sgn, > 0 = sat(s_o/Φ_o)', 'Φ_o',
              'Eq. 32', OBSERVER, low=0.0, component='observer'),
    # --- controller --------------------------------------------------------
    ParamSpec('law', 'nftsmc', 'control law', '', 'Eqs. 4-6, 20-21, 26-27', choices=LAWS,
              component='controller'),
    ParamSpec('use_observer', True, 'feed the observer estimate d̂_f to the law (false: d̂ ≡ 0)',
              'd̂_f', 'Eq. 15', component='controller'),
    _gain('c1', 4, 'state surface s = x3 + c1 x2 + c0 x1', 'c1', 'theory §4',
          component='controller'),
    _gain('c0', 4, 'state surface s = x3 + c1 x2 + c0 x1', 'c0', 'theory §4',
          component='controller'),
    _gain('lambda', 10, 'linear surface gain in w = ṡ + λ s', 'λ', 'Eqs. 20, 26',
          component='controller'),
    _gain('mu', 2, 'terminal surface gain', 'μ', 'Eqs. 20, 26', component='controller'),
    ParamSpec('eta', 0.6, 'terminal exponent, 1/2 < η < 1', 'η', 'Eqs. 20, 26, 27',
              low=0.5, high=1.0, low_open=True, high_open=True, component='controller'),
    _gain('kappa', 1, 'reaching-law power gain', 'κ', 'Eqs. 21, 27', component='controller'),
    _gain('gamma', 3, 'reaching-law linear gain', 'γ', 'Eqs. 21, 27', component='controller'),
    _gain('w_min', 1e-3, 'floor of |w| in the singular factor |w|^(1-1/η) (0 < w_min)', 'w_min',
          'theory §4', component='controller'),
    ParamSpec('phi', 0.0, 'controller boundary layer: 0 = sgn(σ), > 0 = sat(σ/Φ)', 'Φ',
              'Eq. 32', low=0.0, component='controller'),
    _gain('u_max', 100, 'actuator limit |u| <= u_max, integrator held', 'u_max', 'theory §4',
          component='controller'),
    ParamSpec('derivative_mode', 'analytic', 'ḟ, ḃ analytic or delayed Euler difference',
              'ḟ', 'Remark 3', choices=DERIVATIVE_MODES, component='controller'),
    ParamSpec('pp_poles', (-2.0, -2.0, -2.0), 'closed-loop poles of the pole-placement law',
              'k̄', 'Eqs. 4-6', high=0.0, high_open=True, length=3, component='controller'),
    _gain('smc_gain', 1.5, 'switching gain of the classic sgn-SMC', 'K', 'classic SMC',
          component='controller'),
    # --- the reference r(t) the law tracks (none: regulation to 0) ----------
    ParamSpec('reference', 'none', 'what x1 tracks: none (regulation to 0), step (from the '
              'offset by the amplitude at the run\'s start, filtered), sine, or topic '
              '(setpoints from the reference topic, filtered)', 'r', 'theory §9',
              choices=REFERENCES, component='reference'),
    ParamSpec('reference_amplitude', 0.5, "the step's size, the sine's amplitude", 'A',
              'theory §9', low=-1e6, high=1e6, component='reference'),
    ParamSpec('reference_frequency', 0.2, "the sine's frequency (Hz)", 'f_r', 'theory §9',
              low=0.0, high=100.0, component='reference'),
    ParamSpec('reference_offset', 0.0, 'r before a step or the first setpoint; added to '
              'the sine', '', 'theory §9', low=-1e6, high=1e6, component='reference'),
    _gain('reference_time_constant', 0.5, 'time constant of the fourth-order filter a step '
          'or a setpoint passes, a⁴/(s + a)⁴ with a = 1/τ (bounds r\'\'\'\')', 'τ_r',
          'theory §9', component='reference'),
    # --- plant simulator ---------------------------------------------------
    ParamSpec('model', 'example1', "plant model (nominal f, b for observer and controller): "
              "example1, example2 or 'module:attribute'", '', 'Eqs. 33-35', ALL_NODES,
              read_only=True),
    ParamSpec('x0', (-1.0, 1.5, 1.0), 'initial state (x1, x2, x3) of the simulated plant '
              "(the examples': the paper's); setting it while the plant runs (to a new value "
              'or the same) starts a new run from it: state, model time and held u start '
              'again, observer and controller re-initialise', 'x(0)', 'Eqs. 33-35', PLANT, low=-1e6, high=1e6, length=3),
    ParamSpec('rate_hz', 1000.0, 'sample rate of the loop (observer, controller: nominal dt of '
              'the first sample)', '1/Ts', 'theory §5', ALL_NODES, low=0.0, low_open=True,
              high=100000.0, read_only=True),
    ParamSpec('max_interval', 3.0, 'realtime: longest sample interval integrated, in nominal '
              'periods; a longer gap (lost samples, a stall) counts as this long', '',
              'theory §5', OBSERVER + CONTROLLER, low=1.0, high=1000.0),
    ParamSpec('restart_after', 1.0, 'realtime: a silence of the state topic longer than this '
              '(s) starts a new run: observer and controller re-initialise (a restarted '
              'plant, or an outage after which the old integrator state is stale); must '
              'exceed max_interval periods', '', '', OBSERVER + CONTROLLER, low=0.0,
              low_open=True),
    ParamSpec('input_limit', 1e6, 'a state, estimate or command value beyond ±input_limit is '
              'refused like NaN: a value that large is a glitch, not the plant, and taken as '
              'a sample it would wind the law to ±u_max and the observer state far beyond '
              'any plant value', '', '', OBSERVER + CONTROLLER, low=0.0, low_open=True),
    ParamSpec('estimate_timeout', 10.0, 'realtime: nominal periods without an estimate after '
              'which the controller stops waiting for the observer (counted from the stamp '
              'of the newest estimate; armed by the first one)', '', '', CONTROLLER, low=1.0),
    ParamSpec('estimate_hold', 50.0, 'realtime: nominal periods the last estimate is then held; '
              'after that the law runs with d̂ ≡ 0 until estimates come back', '', '',
              CONTROLLER, low=0.0),
    ParamSpec('max_state_age', 50.0, 'realtime: the controller skips a state sample that '
              'arrives more than this many periods later than the quickest of the run (its '
              'command would answer the past: e.g. what a reliable link re-sends after an '
              'outage); 0: never skip', '', '', CONTROLLER, low=0.0),
    ParamSpec('command_source', 'stamped', "realtime: the command input of plant and observer: "
              "stamped (u of the controller's controller_state, which carries the stamp of "
              'the state it answers, so the plant can refuse a command for an old state and '
              'the observer integrates the u of each sample) or bare (std_msgs/Float64 '
              'command, for a controller that publishes nothing else: its age is unknown)',
              '', '', PLANT + OBSERVER, choices=('stamped', 'bare'), read_only=True),
    ParamSpec('command_max_age', 50.0, 'realtime, stamped commands: the plant refuses a command '
              'that answers a state it sent more than this many periods ago (e.g. one a '
              'reliable link re-sends after an outage); 0: any age', '', '', PLANT, low=0.0),
    ParamSpec('command_timeout', 50.0, 'realtime: samples the plant sends without a command '
              'back before it applies safe_command (0: never; armed by the first command); '
              'longer than the gaps a healthy loop has, so a late command is not taken for '
              'a dead controller', '', '', PLANT, low=0.0),
    ParamSpec('safe_command', 'zero', 'what the plant applies when commands stop: zero (u = 0) '
              'or hold (the last u)', '', '', PLANT, choices=('zero', 'hold')),
    ParamSpec('timing_stats', False, 'realtime: the plant also measures '
              'state-to-command latency as it sees it (for benchmarks; costs a subscription)',
              '', '', PLANT, read_only=True),
    ParamSpec('substeps', 10, 'RK4 substeps per sample (ZOH input)', '', 'theory §5', PLANT,
              low=1, high=10000),
    ParamSpec('mode', 'realtime', 'realtime: wall-clock timer, measured dt; lockstep: the plant '
              'drives /clock and waits for the command of each sample, nominal dt', '',
              'theory §5', ALL_NODES,
              choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('wait_for_subscribers', 2, 'the run starts once the state topic has this many '
              'matched readers (observer + controller, a recorder) and, with 2 or more, the '
              'loop is closed: estimate from observer to controller, the command to plant and '
              'observer', '', '', PLANT, low=0, high=1000, read_only=True),
    ParamSpec('u_limit', 100.0, 'actuator range of the simulated plant: a command beyond '
              '±u_limit is applied clipped', '', '', PLANT, low=0.0, low_open=True),
    ParamSpec('reliability', 'best_effort', 'realtime: QoS reliability a loop node asks of the '
              'loop topics it takes (state, estimate, command, controller_state): best_effort '
              'takes each sample as it comes (the loop acts on the freshest), reliable also has '
              'a lost one re-sent, at a heartbeat and acknowledgement exchange per sample; the '
              'loop nodes publish reliable either way, so a reliable reader gets every sample; '
              'lockstep takes every sample reliably whatever this says',
              '', '', ALL_NODES, choices=('reliable', 'best_effort'), read_only=True),
    ParamSpec('qos_depth', 10, 'realtime: keep-last depth of the loop subscriptions (1: only '
              'the freshest sample waits to be taken)', '', '', ALL_NODES, low=1, high=1000,
              read_only=True),
    ParamSpec('drop_rate', 0.0, 'fault injection, realtime: share of the loop messages this '
              'node receives (state, estimate, controller_state, command) that it discards on '
              'arrival, as a lossy link would; 0 in normal use', '', '', ALL_NODES, low=0.0, high=1.0,
              high_open=True),
    ParamSpec('drop_seed', 0, 'fault injection: seed of the drop_rate draws, so a lossy run can '
              'be repeated exactly; 0 draws a fresh seed at start', '', '', ALL_NODES, low=0,
              read_only=True),
    ParamSpec('niceness', -10, 'process priority the node asks for at start where permitted '
              '(like ros2_control\'s realtime priority); 0 leaves it', '', '', ALL_NODES,
              low=-20, high=19, read_only=True),
    ParamSpec('thread_priority', 50, 'realtime: SCHED_FIFO priority of the thread that runs '
              'the node\'s callbacks (its DDS threads one above), where permitted, as '
              'ros2_control\'s controller_manager runs its loop (one line in the log where '
              'not); 0 leaves them at SCHED_OTHER, as lockstep does', '', '',
              ALL_NODES, low=0, high=99, read_only=True),
    ParamSpec('autostart', True, 'configure and activate the node by itself at start (a '
              'managed node: docs/nodes.md); false: it waits unconfigured for a lifecycle '
              'manager (launch, nftsmc lifecycle)', '', '', ALL_NODES, read_only=True),
    ParamSpec('duration', 0.0, 'stop after this many seconds of model time (in realtime as '
              'many on the wall clock, from the run\'s first sample; 0: run until stopped)',
              'T', '', PLANT, low=0.0, read_only=True),
)

_BY_NAME = {spec.name: spec for spec in SCHEMA}

# The paper's Section 4 values, with each example's initial state.  Example 2 does not give
# γ; we use γ = 3 (as in Example 1).
EXAMPLE_PARAMS = MappingProxyType({
    1: MappingProxyType({'k': 2.0, 'beta': 1.0, 'kappa': 1.0, 'lambda': 10.0, 'mu': 2.0,
                         'gamma': 3.0, 'epsilon': 1.0, 'p0': 3, 'q0': 5, 'eta': 0.6,
                         'x0': (-1.0, 1.5, 1.0)}),
    2: MappingProxyType({'k': 2.0, 'beta': 1.5, 'kappa': 2.0, 'lambda': 8.0, 'mu': 2.0,
                         'gamma': 3.0, 'epsilon': 1.0, 'p0': 3, 'q0': 5, 'eta': 0.6,
                         'x0': (0.5, 1.0, 1.0)}),
})


def specs_for(node):
    """The specs the ``node`` declares.

    Parameters
    ----------
    node : {'plant', 'observer', 'controller'}
        The node.

    Returns
    -------
    tuple of ParamSpec
        Its specs, in schema order.
    """
    return tuple(spec for spec in SCHEMA if node in spec.nodes)


#: The observer's own parameters (Eqs. 13-15, the filter), in schema order.
OBSERVER_PARAMS = tuple(spec.name for spec in SCHEMA if spec.component == 'observer')
#: The control law's own parameters, in schema order.
CONTROLLER_PARAMS = tuple(spec.name for spec in SCHEMA if spec.component == 'controller')
#: The reference's parameters, in schema order.
REFERENCE_PARAMS = tuple(spec.name for spec in SCHEMA if spec.component == 'reference')
_COMPONENT_PARAMS = {'observer': OBSERVER_PARAMS, 'controller': CONTROLLER_PARAMS,
                     'reference': REFERENCE_PARAMS}


def _names_of(component):
    try:
        return _COMPONENT_PARAMS[component]
    except KeyError:
        raise ValueError(f'component must be one of {", ".join(COMPONENTS)}, '
                         f'got {component!r}') from None


class Parameters(Mapping):
    """A validated parameter set, read-only: what :func:`validate` returns.

    Its components' parts are cut once, when it is made (those whose parameters it holds:
    a node's set holds its own components'), so a component handed it takes its part
    without checking it again.

    Parameters
    ----------
    values : mapping
        {name: value}, already validated (:func:`validate` makes these).
    """

    __slots__ = ('_values', '_parts')

    def __init__(self, values):
        self._values = MappingProxyType(dict(values))
        self._parts = MappingProxyType({
            component: MappingProxyType({name: self._values[name] for name in names})
            for component, names in _COMPONENT_PARAMS.items()
            if all(name in self._values for name in names)})

    def __getitem__(self, name):
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

    def __repr__(self):
        return f'Parameters({dict(self._values)!r})'

    def part(self, component):
        """The parameters of ``component``, read-only, in schema order.

        Parameters
        ----------
        component : {'observer', 'controller', 'reference'}
            The core object.

        Returns
        -------
        types.MappingProxyType
            {name: value} of just its parameters.

        Raises
        ------
        ValueError
            If this set lacks some of them, or ``component`` is not one of
            :data:`COMPONENTS`.
        """
        if component in self._parts:
            return self._parts[component]
        return component_params(component, self._values)    # raises: some are missing


def component_params(component, values):
    """The parameters of ``component`` in ``values``, as a read-only mapping of just those.

    Parameters
    ----------
    component : {'observer', 'controller', 'reference'}
        The core object.
    values : mapping
        A validated mapping (:func:`validate`, or a node's).

    Returns
    -------
    types.MappingProxyType
        {name: value} of the parameters of ``component``, in schema order.

    Raises
    ------
    ValueError
        Naming the parameters of ``component`` that ``values`` lacks; or if ``component``
        is not one of :data:`COMPONENTS`.
    """
    if isinstance(values, Parameters):
        return values.part(component)
    names = _names_of(component)
    missing = [name for name in names if name not in values]
    if missing:
        raise ValueError(f'missing {component} parameter(s): {", ".join(missing)}')
    return MappingProxyType({name: values[name] for name in names})


def observer_params(values):
    """The observer's parameters (:data:`OBSERVER_PARAMS`) of ``values``, read-only.

    Parameters
    ----------
    values : mapping
        A validated mapping (:func:`validate`, or a node's).

    Returns
    -------
    types.MappingProxyType
        {name: value} of just those.

    Raises
    ------
    ValueError
        Naming the observer's parameters that ``values`` lacks.
    """
    return component_params('observer', values)


def controller_params(values):
    """The control law's parameters (:data:`CONTROLLER_PARAMS`) of ``values``, read-only.

    Parameters
    ----------
    values : mapping
        A validated mapping (:func:`validate`, or a node's).

    Returns
    -------
    types.MappingProxyType
        {name: value} of just those.

    Raises
    ------
    ValueError
        Naming the law's parameters that ``values`` lacks.
    """
    return component_params('controller', values)


def check_component(component, params):
    """What ``component`` takes of ``params``: the part of a validated :class:`Parameters`
    as it was cut, or ``params`` itself if its names are exactly those of ``component``.

    Parameters
    ----------
    component : {'observer', 'controller', 'reference'}
        The core object.
    params : Parameters or mapping
        A validated set, or just the component's parameters.

    Returns
    -------
    mapping
        The component's parameters.

    Raises
    ------
    ValueError
        Naming the unknown and the missing ones (a whole parameter set, say, where
        :func:`observer_params` or :func:`controller_params` of it belongs); or if
        ``component`` is not one of :data:`COMPONENTS`.
    """
    if isinstance(params, Parameters):
        return params.part(component)
    expected = set(_names_of(component))
    unknown = sorted(set(params) - expected)
    missing = [name for name in _names_of(component) if name not in params]
    if unknown or missing:
        problems = ([f'unknown: {", ".join(unknown)}'] if unknown else []) + (
            [f'missing: {", ".join(missing)}'] if missing else [])
        raise ValueError(f'the {component} takes only its own parameters '
                         f'({component}_params(values)); {"; ".join(problems)}')
    return params


def defaults():
    """All parameters at their schema defaults (Example 1).

    Returns
    -------
    dict
        {name: default} of every spec of :data:`SCHEMA`.
    """
    return {spec.name: spec.default for spec in SCHEMA}


def for_example(example):
    """Defaults with the paper's values for ``example`` applied.

    Parameters
    ----------
    example : {1, 2}
        The paper's example; its values (:data:`EXAMPLE_PARAMS`) and model ``example1`` or
        ``example2`` replace the defaults.

    Returns
    -------
    Parameters
        The validated parameter set (:func:`validate`).
    """
    return validate({**defaults(), **EXAMPLE_PARAMS[example], 'model': f'example{example}'})


def coerce(name, value):
    """Convert ``value`` (e.g. parsed from YAML or a CLI string) to the type of ``name``.

    Integers are accepted for floats, and a float of integral value for an integer (3.0 as
    3); nothing else is converted silently.

    Parameters
    ----------
    name : str
        A parameter of :data:`SCHEMA`.
    value : object
        Its value; a sequence (not a string) of numbers for a float array.

    Returns
    -------
    float, int, bool, str or tuple of float
        ``value`` as the parameter's type.

    Raises
    ------
    KeyError
        For an unknown name.
    ValueError
        For a wrong type (a bool is no number).
    """
    if name not in _BY_NAME:
        raise KeyError(f'unknown parameter {name!r}')
    spec = _BY_NAME[name]
    kind = spec.kind
    if kind is tuple:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
            raise ValueError(f'{name} needs a list of {spec.length} numbers')
        return tuple(_number(name, v, float) for v in value)
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ValueError(f'{name} must be true or false, got {value!r}')
    if kind is str:
        if isinstance(value, str):
            return value
        raise ValueError(f'{name} must be a string, got {value!r}')
    return _number(name, value, kind)


def _number(name, value, kind):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name} must be a number, got {value!r}')
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f'{name} must be an integer, got {value!r}')
        return int(value)
    return float(value)


def validate(params, node=None):
    """Check a complete parameter mapping; return it frozen, or raise ``ValueError``.

    Complete means every parameter of the schema, or with ``node`` every
    parameter that node declares.  Unknown names are errors, never ignored.  Each value is
    converted (:func:`coerce`) and checked against its spec, then the cross-field rules
    p0 < q0, τ_d >= Ts and, in realtime, restart_after > max_interval periods are checked;
    lockstep needs drop_rate 0.

    Parameters
    ----------
    params : mapping
        {name: value}.
    node : {'plant', 'observer', 'controller'}, optional
        The node whose parameters ``params`` are; None, the default: the whole schema.

    Returns
    -------
    Parameters
        The converted values, read-only, with each component's part cut.

    Raises
    ------
    ValueError
        For an unknown or missing name, a value of the wrong type or outside its range, or a
        cross-field rule broken.
    """
    expected = {spec.name for spec in (specs_for(node) if node else SCHEMA)}
    unknown = sorted(set(params) - expected)
    if unknown:
        raise ValueError(f'unknown parameter(s): {", ".join(unknown)}')
    missing = sorted(expected - set(params))
    if missing:
        raise ValueError(f'missing parameter(s): {", ".join(missing)}')
    checked = {}
    for name, value in params.items():
        value = coerce(name, value)
        reason = _BY_NAME[name].check(value)
        if reason:
            raise ValueError(reason)
        checked[name] = value
    if 'p0' in checked and checked['p0'] >= checked['q0']:
        raise ValueError(f'p0 must be smaller than q0, got p0 = {checked["p0"]}, '
                         f'q0 = {checked["q0"]}')
    if 'tau_d' in checked and checked['tau_d'] * checked['rate_hz'] < 1.0:
        # explicit Euler of the filter: Ts/τ_d > 2 diverges, > 1 overshoots
        raise ValueError(f'tau_d = {checked["tau_d"]:g} s is shorter than one sample period '
                         f'({1 / checked["rate_hz"]:g} s at {checked["rate_hz"]:g} Hz)')
    if 'restart_after' in checked and checked['mode'] == 'realtime' and \
            checked['restart_after'] * checked['rate_hz'] <= checked['max_interval']:
        # a gap up to max_interval periods is a stall of the same run, not a new run
        raise ValueError(f'restart_after = {checked["restart_after"]:g} s must be longer than '
                         f'max_interval = {checked["max_interval"]:g} periods '
                         f'({checked["max_interval"] / checked["rate_hz"]:g} s)')
    if checked.get('mode') == 'lockstep' and checked.get('drop_rate', 0.0) != 0.0:
        # lockstep waits for every sample: a lost one stalls the run until it is re-sent
        raise ValueError(f'drop_rate = {checked["drop_rate"]!r} needs mode = realtime '
                         '(lockstep waits for every sample)')
    return Parameters(checked)


def markdown_table():
    """The parameter table of the README, generated from :data:`SCHEMA`.

    Returns
    -------
    str
        The markdown table, one row per spec.
    """
    rows = ['| name | nodes | meaning | paper | default | range |',
            '|---|---|---|---|---|---|']
    for spec in SCHEMA:
        default = spec.default
        if isinstance(default, tuple):
            default = '[' + ', '.join(f'{v:g}' for v in default) + ']'
        elif isinstance(default, bool):
            default = str(default).lower()
        paper = ' '.join(x for x in (spec.symbol, f'({spec.equation})' if spec.equation else '')
                         if x)
        cells = (f'`{spec.name}`', ', '.join(spec.nodes), spec.description, paper, default,
                 spec.range_text() + (' (read-only)' if spec.read_only else ''))
        rows.append('| ' + ' | '.join(str(c).replace('|', '\\|') for c in cells) + ' |')
    return '\n'.join(rows)
