"""Each loop node's health on ``/diagnostics``, once a second, as ROS control stacks report it.

A fault that can happen on every message (a garbled input, a late state, an estimate the
controller completed differently) is *counted*, never logged where it happens: rclpy's
logger builds its caller record before its throttling applies, so a rate-limited log on a
per-message path costs as much as any other, and a loop whose faults grow under load would
fall further behind the more it falls behind.  Once a second a
timer publishes one ``diagnostic_msgs/DiagnosticStatus`` per node on ``/diagnostics``
(a ``DiagnosticArray``, as ros2_control's controller_manager reports its periodicity):
its rate, the period mean/std/max of the samples it took, and the counts of the second;
and logs one line naming the faults of that second, if there were any.  A change of state
(a fallback entered or left, the safe command) is logged by the node once, when it
happens.

:class:`LoopStats` is the counting, free of ROS; :class:`Diagnostics` the node's timer and
publisher.
"""
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ['LoopStats', 'Diagnostics', 'read_diagnostic', 'TOPIC', 'OK', 'WARN', 'ERROR',
           'LATE_LIMIT']

TOPIC = '/diagnostics'
OK, WARN, ERROR = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
LEVELS = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}
LATE_LIMIT = 0.01      # share of a second's samples late or unanswered beyond which: WARN


class LoopStats:
    """Samples and fault counts of one node over the current window (a second) and in all.

    :meth:`sample` takes the stamp (ns) of each sample the node handled; the period
    statistics are of the stamps' differences, so they cost no clock read.  :meth:`count`
    adds to a named count.  :meth:`window` returns the window's figures and starts the next.
    Nothing here allocates per sample.

    Parameters
    ----------
    rate_hz : float
        The node's nominal sample rate.
    names : tuple of str, optional
        The counts known from the start, reported 0 while nothing is counted; () by default.

    Attributes
    ----------
    samples, samples_total : int
        Samples of the current window, and of the windows ended.
    counts, totals : dict
        {name: count} of the current window, and of the windows ended.
    """

    def __init__(self, rate_hz, names=()):
        self.nominal_ms = 1e3 / rate_hz
        self.totals = dict.fromkeys(names, 0)
        self.counts = dict.fromkeys(names, 0)
        self.samples = self.samples_total = 0
        self._last = None
        self._n = 0
        self._sum = self._sumsq = self._max = 0.0

    def sample(self, stamp_ns):
        """The node handled the sample stamped ``stamp_ns``.

        Its period, the difference to the previous stamp, is measured if that is older (not
        after :meth:`restart`).

        Parameters
        ----------
        stamp_ns : int
            The sample's stamp, in nanoseconds.
        """
        self.samples += 1
        last, self._last = self._last, stamp_ns
        if last is not None and stamp_ns > last:
            period = (stamp_ns - last) * 1e-6
            self._n += 1
            self._sum += period
            self._sumsq += period * period
            if period > self._max:
                self._max = period

    def count(self, name, n=1):
        """Add ``n`` to the count ``name``.

        Parameters
        ----------
        name : str
            The count; a new name starts at 0.
        n : int, optional
            1 by default.
        """
        self.counts[name] = self.counts.get(name, 0) + n

    def total(self, name):
        """The count ``name`` in all: the seconds reported and this one so far.

        Parameters
        ----------
        name : str
            The count.

        Returns
        -------
        int
            Its total.
        """
        return self.totals.get(name, 0) + self.counts.get(name, 0)

    def restart(self):
        """A new run: the next sample's period is not measured from the old run's last."""
        self._last = None

    def window(self, seconds):
        """The figures of the window of ``seconds`` just ended.

        The counts and period statistics start again, the totals go on.

        Parameters
        ----------
        seconds : float
            The window's length.

        Returns
        -------
        dict
            {name: value}: ``samples``, ``samples_total``, ``rate_hz``; ``period_mean_ms``,
            ``period_std_ms`` and ``period_max_ms`` if a period was measured; each count, and
            each count's total as ``<name>_total``.
        """
        self.samples_total += self.samples
        figures = {'samples': self.samples, 'samples_total': self.samples_total,
                   'rate_hz': self.samples / seconds}
        if self._n:
            mean = self._sum / self._n
            figures.update(period_mean_ms=mean, period_std_ms=math.sqrt(
                max(self._sumsq / self._n - mean * mean, 0.0)), period_max_ms=self._max)
        for name, value in self.counts.items():
            self.totals[name] = self.totals.get(name, 0) + value
            figures[name] = value
        figures.update({f'{name}_total': value for name, value in self.totals.items()})
        self.counts = dict.fromkeys(self.counts, 0)
        self.samples = self._n = 0
        self._sum = self._sumsq = self._max = 0.0
        return figures


class Diagnostics:
    """One DiagnosticStatus of ``node`` a second on ``/diagnostics`` from ``stats``.

    The timer runs on the node's clock: wall time in realtime, the driven clock in tests,
    sim time in lockstep.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; the status is named ``<node name>: loop``.
    stats : LoopStats
        The node's counting; a window ends with each report.
    assess : callable
        ``assess(figures)`` returns (level, message) for the window's figures.
    faults : tuple of str, optional
        Faults counted in the window (the names in ``faults``) are logged in one line; ()
        by default.
    extra : callable, optional
        ``extra()`` returns any {name: value} to report beside them (a fallback mode, a
        state); nothing by default.
    period : float, optional
        Seconds between reports, 1.0 by default.
    slips : tuple of str, optional
        Counts logged with the faults only in a window that ``assess`` does not call OK; ()
        by default.
    """

    def __init__(self, node, stats, assess, faults=(), extra=dict, period=1.0, slips=()):
        self.node, self.stats, self.assess, self.extra = node, stats, assess, extra
        self.faults, self.slips = tuple(faults), tuple(slips)
        self.period = period
        self.name = f'{node.get_name()}: loop'
        self.last = None             # the last status published, as {name: value}
        self._publisher = node.create_publisher(DiagnosticArray, TOPIC, 10)
        node.create_timer(period, self.report)

    def report(self):
        """Publish the window's status and log its faults, if any: the timer's callback."""
        figures = self.stats.window(self.period)
        figures.update(self.extra())
        level, message = self.assess(figures)
        status = DiagnosticStatus(level=level, name=self.name, message=message,
                                  hardware_id='nftsmc')
        status.values = [KeyValue(key=key, value=_text(value)) for key, value in figures.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self._publisher.publish(array)
        self.last = {'level': LEVELS[level], 'message': message, **figures}
        # slips (late, dropped, ...) in a window the node calls OK are normal: /diagnostics
        # carries them, the log does not
        logged = self.faults + (self.slips if level != OK else ())
        seen = [f'{figures[name]} {name.replace("_", " ")}' for name in logged
                if figures.get(name)]
        if seen:
            self.node.get_logger().warning(f'in the last {self.period:g} s: ' + ', '.join(seen)
                                           + f' ({LEVELS[level]}: {message})')


def _text(value):
    if isinstance(value, float):
        return f'{value:.6g}'
    return '' if value is None else str(value)


def read_diagnostic(status):
    """{name: value} of a DiagnosticStatus message's values (numbers parsed).

    With its ``level`` (OK/WARN/ERROR) and ``message``: what `nftsmc run` and the dashboard
    show.

    Parameters
    ----------
    status : diagnostic_msgs.msg.DiagnosticStatus
        The status.

    Returns
    -------
    dict
        ``level``, ``message`` and each value: an int if written as one, else a float if it
        parses as a number, else the text.
    """
    values = {'level': LEVELS.get(bytes(status.level), repr(status.level)),
              'message': status.message}
    for pair in status.values:
        try:
            number = float(pair.value)
            values[pair.key] = int(number) if number.is_integer() and '.' not in pair.value \
                and 'e' not in pair.value else number
        except ValueError:
            values[pair.key] = pair.value
    return values
