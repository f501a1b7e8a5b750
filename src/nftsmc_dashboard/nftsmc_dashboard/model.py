"""What the dashboard does without ROS: the samples it plots, the requests it accepts, the
messages it sends.

* :class:`SampleJoiner` joins the loop's stamped topics into rows of :data:`SIGNALS`,
  by stamp, keeping at most ``max_rate`` rows per second of model time and the first
  sample of every run (decimation on the server: the loop runs at 1 kHz, a plot needs far
  less); :class:`History` keeps the last
  ``window`` seconds, which a page gets when it connects.
* :func:`parse_request` checks a request of the page (JSON text) against the parameters the
  nodes declared (:func:`parameter_info` of their descriptors) before anything reaches ROS.
* :func:`allowed_origins` is the Origin check of the websocket.
* The message shapes: :func:`samples_message`, :func:`parameters_message`,
  :func:`changed_message`, :func:`result_message`, :func:`hello_message`; :func:`dumps`
  never writes NaN or Infinity (JSON has neither).
"""
import argparse
from collections import deque
from dataclasses import dataclass
import ipaddress
import json
import math

__all__ = ['SIGNALS', 'NODES', 'TYPES', 'SampleJoiner', 'History', 'RequestError', 'Request',
           'parameter_info', 'choices_of', 'parse_request', 'allowed_origins', 'dumps',
           'samples_message', 'parameters_message', 'changed_message', 'result_message',
           'hello_message', 'MAX_REQUEST_BYTES', 'SetpointRequest', 'typed_value',
           'port_number', 'is_loopback']

#: The columns of a sample row: the plant's model time, then what the page plots; r is the
#: reference x1 tracks (None while the controller tracks none).
SIGNALS = ('t', 'x1', 'x2', 'x3', 'u', 'd', 'd_hat_f', 's', 'sigma', 'r')
_TRACKED = 'r'       # on reference_state, only while the controller tracks a reference
#: The nodes whose parameters the page shows and sets, and nothing else.
NODES = ('controller', 'observer', 'plant')
#: ROS parameter type codes (rcl_interfaces/ParameterType) -> the page's names.
TYPES = {1: 'bool', 2: 'integer', 3: 'double', 4: 'string', 8: 'double_array'}
MAX_REQUEST_BYTES = 16384
_MAX_STRING = 256
_MAX_ARRAY = 64
_MAX_VALUES = 64
_INT_LIMIT = 2 ** 63


class SampleJoiner:
    """Rows of :data:`SIGNALS` from the stamped loop messages, joined by stamp.

    ``fields`` is the topic contract, {topic: names of the values in order}
    (nftsmc_ros.interface.FIELDS); ``t`` is the plant's model time (``t_model`` of
    ``disturbance``), which counts from each run's start in realtime and lockstep alike.
    Every state opens a row, which the other topics fill; a message stamped after the
    newest state seen waits for its state (messages are taken in batches, topic by topic:
    its state may be in the next batch).  A row is taken once complete, or incomplete
    after ``expire`` s of newer states (a silent controller: the plant's state still
    shows, the rest as gaps).  Decimation comes at the take, on model time: a row is kept
    if it falls in a new bucket of 1/``max_rate`` s of its run (so at most that many rows
    a second, whatever the loop's rate), and always when its t is earlier than the row
    before, the first sample of a new run (its stamp may share a bucket with the old
    run's last: stamps continue across runs).
    """

    def __init__(self, fields, max_rate=250.0, expire=0.5, state='state',
                 disturbance='disturbance'):
        if not max_rate > 0:
            raise ValueError(f'max_rate must be > 0, got {max_rate}')
        self.bucket_ns = int(1e9 / max_rate)
        self.expire_ns = int(expire * 1e9)
        self.state, self.disturbance = state, disturbance
        wanted = set(SIGNALS) | {'t_model'}
        self.picks = {topic: [(i, name) for i, name in enumerate(names) if name in wanted]
                      for topic, names in fields.items()}
        self.pending = {}          # stamp -> row (dict), in the order the states came
        self.early = {}            # stamp -> values of a state not seen yet
        self.newest_ns = None      # of the newest state
        self.offsets = deque(maxlen=8)   # (first stamp seen, stamp - model time) of each run
        self.last_t = None         # model time of the last row taken, kept or not
        self.last_bucket = None    # model-time bucket of the last row kept
        self.tracked_ns = None     # stamp of the newest row with an r

    def add(self, topic, stamp_ns, values):
        """One decoded message of ``topic``: (stamp, values in FIELDS order)."""
        if topic == self.state:
            self.newest_ns = stamp_ns
            row = self.pending[stamp_ns] = self.early.pop(stamp_ns, {})
        else:
            row = self.pending.get(stamp_ns)
            if row is None:
                if self.newest_ns is not None and stamp_ns <= self.newest_ns:
                    return               # of a state taken already (or lost)
                if len(self.early) > 1000:
                    self.early.clear()   # states that never came (a plant gone)
                row = self.early.setdefault(stamp_ns, {})
        for index, name in self.picks.get(topic, ()):
            if index < len(values):
                value = values[index]
                row[name] = value if math.isfinite(value) else None
                if name == _TRACKED:
                    self.tracked_ns = max(stamp_ns, self.tracked_ns or stamp_ns)
        if topic == self.disturbance and row.get('t_model') is not None:
            offset = stamp_ns - round(row['t_model'] * 1e9)
            if not self.offsets or abs(offset - self.offsets[-1][1]) > 1000:  # a new run
                self.offsets.append((stamp_ns, offset))

    def _model_time(self, stamp_ns):
        """The model time of a state whose ``disturbance`` was lost: from the offset of the
        run that stamp belongs to (stamps grow across runs), None before any."""
        if not self.offsets:
            return None
        offset = next((offset for first_ns, offset in reversed(self.offsets)
                       if first_ns <= stamp_ns), self.offsets[0][1])
        return (stamp_ns - offset) / 1e9

    def take(self):
        """The rows done so far and kept, in the order of their states, as lists in SIGNALS
        order.

        Done: complete; or incomplete before a complete one (each topic comes in order, so
        what it lacks was lost on the way: best effort), or older than ``expire``.  r makes
        a row complete only while the controller tracks (an r came within ``expire``).
        """
        rows = []
        stamps = list(self.pending)
        tracking = self.tracked_ns is not None and \
            self.newest_ns - self.tracked_ns < self.expire_ns
        complete = [len(self.pending[stamp]) + (not tracking and _TRACKED not in
                                                self.pending[stamp]) == len(SIGNALS)
                    for stamp in stamps]      # the signals, t as t_model
        last_complete = max((i for i, done in enumerate(complete) if done), default=-1)
        for i, stamp in enumerate(stamps):
            row = self.pending[stamp]
            if i > last_complete and 0 <= self.newest_ns - stamp < self.expire_ns:
                break       # not done yet: keep the order
            del self.pending[stamp]
            t = row.get('t_model')
            if t is None:
                t = self._model_time(stamp)
            if t is None:
                continue
            bucket = round(t * 1e9) // self.bucket_ns
            new_run = self.last_t is not None and t < self.last_t
            self.last_t = t
            if new_run or bucket != self.last_bucket:
                self.last_bucket = bucket
                rows.append([t] + [row.get(name) for name in SIGNALS[1:]])
        return rows


class History:
    """The last ``window`` seconds of rows (by their t), and where each run starts.

    :meth:`extend` returns the batches to send: a row whose t is earlier than the last one
    starts a new run (the plant restarted, or ``x0`` changed), and the page clears its
    plots there.
    """

    def __init__(self, window=10.0):
        if not window > 0:
            raise ValueError(f'window must be > 0, got {window}')
        self.window = window
        self.rows = deque()

    def extend(self, rows):
        """Add ``rows``; returns [(new_run, rows), ...] in order."""
        batches = []
        for row in rows:
            new_run = bool(self.rows) and row[0] < self.rows[-1][0]
            if new_run:
                self.rows.clear()
            if new_run or not batches:
                batches.append((new_run, []))
            batches[-1][1].append(row)
            self.rows.append(row)
        if self.rows:
            newest = self.rows[-1][0]
            while self.rows[0][0] < newest - self.window:
                self.rows.popleft()
        return batches

    def snapshot(self):
        return list(self.rows)


# --- parameters -----------------------------------------------------------------------------
def choices_of(type_name, additional_constraints):
    """The admissible strings of a string parameter, from its descriptor's
    ``additional_constraints`` as the nodes write it (``range: a, b, c``;
    nftsmc_ros.parameters.descriptor_for); () if it names no choices."""
    text = additional_constraints or ''
    if type_name != 'string' or not text.startswith('range: '):
        return ()
    items = tuple(item.strip() for item in text[len('range: '):].split(','))
    if len(items) < 2 or not all(item and item.replace('_', '').isalnum() for item in items):
        return ()        # e.g. 'non-empty string': free text
    return items


def parameter_info(name, type_code, value, description='', read_only=False,
                   float_range=None, integer_range=None, additional_constraints=''):
    """What the page needs of one parameter (plain data of its ROS descriptor and value).

    ``float_range``/``integer_range``: (from, to) or None; an infinite bound becomes None.
    """
    type_name = TYPES.get(type_code, 'other')
    bounds = float_range or integer_range
    low, high = bounds if bounds else (None, None)
    return {
        'name': name, 'type': type_name, 'value': _plain(value),
        'description': description or '', 'read_only': bool(read_only) or type_name == 'other',
        'min': _finite_or_none(low), 'max': _finite_or_none(high),
        'choices': list(choices_of(type_name, additional_constraints)),
        'constraints': additional_constraints or '',
    }


def _finite_or_none(value):
    return value if value is not None and math.isfinite(value) else None


def _plain(value):
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return [_plain(v) for v in value]


class RequestError(ValueError):
    """A request of the page refused before it reached ROS; ``id`` is its id if it had one."""

    def __init__(self, reason, request_id=None, node=None):
        super().__init__(reason)
        self.request_id, self.node = request_id, node


@dataclass(frozen=True)
class Request:
    """A checked set request: ``values`` typed as the node declared them."""
    id: int
    node: str
    values: dict
    atomic: bool


#: The lifecycle transitions the page may ask of a loop node (a managed node: docs/nodes.md)
TRANSITIONS = ('activate', 'deactivate')


@dataclass(frozen=True)
class TransitionRequest:
    """A checked lifecycle request: ``transition`` (one of :data:`TRANSITIONS`) of ``node``."""
    id: int
    node: str
    transition: str


def lifecycle_message(node, state):
    """A loop node's lifecycle state, as it announced it on ``lifecycle``."""
    return {'type': 'lifecycle', 'node': node, 'state': str(state)}


def _reject_constant(name):
    raise RequestError(f'{name} is not a number the nodes take')


def parse_request(text, catalogue):
    """The :class:`Request` of the page's message ``text``, or :class:`RequestError` with
    the reason.

    ``catalogue``: {node: {name: parameter_info}} of the nodes that answered.  A set
    request is ``{"type": "set", "id": N, "node": NODE, "values": {NAME: VALUE, ...},
    "atomic": BOOL}``: NODE one of :data:`NODES` and answering, every NAME declared by it
    and not read-only, every VALUE of its declared type and finite (ranges and cross-field
    rules are the node's to judge: its reason is the one to show).  A lifecycle request is
    ``{"type": "transition", "id": N, "node": NODE, "transition": T}``, T one of
    :data:`TRANSITIONS` (:class:`TransitionRequest`; whether the node's state allows it is
    the node's to judge).  A setpoint request is ``{"type": "setpoint", "id": N, "value":
    V}``, V a finite number, for the controller's ``reference`` topic
    (:class:`SetpointRequest`).
    """
    if isinstance(text, bytes):
        raise RequestError('requests are JSON text')
    if len(text.encode()) > MAX_REQUEST_BYTES:
        raise RequestError(f'request longer than {MAX_REQUEST_BYTES} bytes')
    try:
        document = json.loads(text, parse_constant=_reject_constant)
    except RequestError:
        raise
    except ValueError as exc:
        raise RequestError(f'request is not JSON: {exc}') from None
    if not isinstance(document, dict):
        raise RequestError('request must be a JSON object')
    request_id = document.get('id')
    if isinstance(request_id, bool) or not isinstance(request_id, int) \
            or not 0 <= request_id < 2 ** 53:
        raise RequestError('request needs an integer id')
    node = document.get('node')
    if document.get('type') == 'transition':
        return _transition_request(document, request_id, node)
    if document.get('type') == 'setpoint':
        return _setpoint_request(document, request_id)
    if document.get('type') != 'set':
        raise RequestError('a request is "set", "transition" or "setpoint"', request_id)
    unknown = sorted(set(document) - {'type', 'id', 'node', 'values', 'atomic'})
    if unknown:
        raise RequestError(f'unknown field(s) in request: {", ".join(unknown)}', request_id)
    if node not in NODES:
        raise RequestError(f'node must be one of {", ".join(NODES)}', request_id)
    if node not in catalogue:
        raise RequestError(f'node {node} does not answer', request_id, node)
    atomic = document.get('atomic', False)
    if not isinstance(atomic, bool):
        raise RequestError('atomic must be true or false', request_id, node)
    values = document.get('values')
    if not isinstance(values, dict) or not values:
        raise RequestError('values must be a non-empty object', request_id, node)
    if len(values) > _MAX_VALUES:
        raise RequestError(f'at most {_MAX_VALUES} values in one request', request_id, node)
    declared = catalogue[node]
    checked = {}
    for name, value in values.items():
        info = declared.get(name)
        if info is None:
            raise RequestError(f'{node} declares no parameter {name!r}', request_id, node)
        if info['read_only']:
            raise RequestError(f'{name} is read-only (a change needs a restart)', request_id,
                               node)
        try:
            checked[name] = typed_value(name, info['type'], value)
        except ValueError as exc:
            raise RequestError(str(exc), request_id, node) from None
    return Request(request_id, node, checked, atomic)


def _transition_request(document, request_id, node):
    unknown = sorted(set(document) - {'type', 'id', 'node', 'transition'})
    if unknown:
        raise RequestError(f'unknown field(s) in request: {", ".join(unknown)}', request_id)
    if node not in NODES:
        raise RequestError(f'node must be one of {", ".join(NODES)}', request_id)
    transition = document.get('transition')
    if transition not in TRANSITIONS:
        raise RequestError(f'transition must be one of {", ".join(TRANSITIONS)}', request_id,
                           node)
    return TransitionRequest(request_id, node, transition)


@dataclass(frozen=True)
class SetpointRequest:
    """A checked setpoint for x1: ``value``, finite."""
    id: int
    value: float


def _setpoint_request(document, request_id):
    unknown = sorted(set(document) - {'type', 'id', 'value'})
    if unknown:
        raise RequestError(f'unknown field(s) in request: {", ".join(unknown)}', request_id)
    try:
        value = float(_number('setpoint', document.get('value')))
    except ValueError as exc:
        raise RequestError(str(exc), request_id, 'controller') from None
    return SetpointRequest(request_id, value)


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name} must be a number, got {value!r}')
    if not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    return value


def typed_value(name, type_name, value):
    """``value`` as the type the node declared (a :data:`TYPES` name), or ValueError with
    the reason."""
    if type_name == 'double':
        return float(_number(name, value))
    if type_name == 'integer':
        value = _number(name, value)
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f'{name} must be an integer, got {value!r}')
        if abs(value) >= _INT_LIMIT:
            raise ValueError(f'{name} is beyond the 64-bit integers')
        return int(value)
    if type_name == 'bool':
        if not isinstance(value, bool):
            raise ValueError(f'{name} must be true or false, got {value!r}')
        return value
    if type_name == 'string':
        if not isinstance(value, str):
            raise ValueError(f'{name} must be a string, got {value!r}')
        if len(value) > _MAX_STRING:
            raise ValueError(f'{name} is longer than {_MAX_STRING} characters')
        return value
    if type_name == 'double_array':
        if not isinstance(value, list):
            raise ValueError(f'{name} must be a list of numbers, got {value!r}')
        if not 0 < len(value) <= _MAX_ARRAY:
            raise ValueError(f'{name} must hold 1 to {_MAX_ARRAY} numbers')
        return [float(_number(name, v)) for v in value]
    raise ValueError(f'{name} is of a type that is not set from here')


# --- origins ----------------------------------------------------------------------------------
def _url_host(host):
    try:
        return f'[{host}]' if ipaddress.ip_address(host).version == 6 else host
    except ValueError:
        return host


def is_loopback(host, wildcard=False):
    """Whether ``host`` (an address or ``localhost``) is a loopback address; with
    ``wildcard``, whether it is the any-address (0.0.0.0, ::) instead."""
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return host == 'localhost' and not wildcard
    return address.is_unspecified if wildcard else address.is_loopback


def allowed_origins(host, port, extra=()):
    """The Origins a websocket may come from: the page's own, ``http://HOST:PORT``; for a
    loopback or wildcard address also the loopback names of it; and ``extra``."""
    origins = {f'http://{_url_host(host)}:{port}'}
    if is_loopback(host) or is_loopback(host, wildcard=True):
        origins |= {f'http://{name}:{port}' for name in ('localhost', '127.0.0.1', '[::1]')}
    return origins | {origin.rstrip('/') for origin in extra}


def port_number(text):
    """The TCP port of a command line's ``text`` (0: any free one); argparse's
    ArgumentTypeError with the reason."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a port number: {text!r}') from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f'port must be 0-65535 (0: any free one), got {port}')
    return port


# --- messages ---------------------------------------------------------------------------------
def dumps(message):
    """JSON text of a message; a NaN or Infinity in it is a bug, not a value."""
    return json.dumps(message, allow_nan=False, separators=(',', ':'))


def hello_message(window, max_rate, push_rate, nodes=NODES):
    return {'type': 'hello', 'signals': list(SIGNALS), 'window': window, 'max_rate': max_rate,
            'push_rate': push_rate, 'nodes': list(nodes)}


def samples_message(rows, new_run=False):
    """Rows of :data:`SIGNALS` (None where a value is missing); ``new_run``: a new run starts
    with the first, the page clears its plots."""
    return {'type': 'samples', 'new_run': bool(new_run), 'rows': rows}


def parameters_message(node, parameters, available=True):
    """Every parameter of ``node`` (a list of :func:`parameter_info`), or that it is gone."""
    return {'type': 'parameters', 'node': node, 'available': bool(available),
            'parameters': list(parameters) if available else []}


def changed_message(node, values):
    """Values ``node`` now holds after a change, whoever made it (/parameter_events)."""
    return {'type': 'changed', 'node': node, 'values': {k: _plain(v) for k, v in values.items()}}


def diagnostics_message(node, status):
    """A loop node's last second as it reported it on /diagnostics (nftsmc_ros.diagnostics:
    ``level``, ``message`` and its figures); a figure that is not finite becomes None."""
    return {'type': 'diagnostics', 'node': node, 'level': str(status.get('level', '')),
            'message': str(status.get('message', '')),
            'figures': {k: _plain(v) for k, v in status.items() if k not in ('level', 'message')}}


def result_message(request_id, node, names, successful, reason=''):
    """The answer to a set request: the node's own reason when it refused."""
    return {'type': 'result', 'id': request_id, 'node': node, 'names': list(names),
            'ok': bool(successful), 'reason': reason or ''}
