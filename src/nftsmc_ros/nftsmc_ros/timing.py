"""Loop timing as the plant sees it: its own sample period, and state-to-command latency.

No rclpy: the plant feeds it stamps and arrival times (wall-clock ns).  Buffers are
preallocated numpy arrays, so a 1 kHz callback allocates nothing.
"""
import numpy as np

__all__ = ['PlantTiming']


class PlantTiming:
    """The plant's sample period and state-to-command latency, from stamps and arrival times.

    The buffers are preallocated: recording a sample allocates nothing.

    Parameters
    ----------
    rate_hz : float
        The nominal sample rate.
    capacity : int, optional
        The samples and answers recorded at most (beyond, they are not); 1_000_000 by
        default.
    """

    def __init__(self, rate_hz, capacity=1_000_000):
        self.period_ms = 1e3 / rate_hz
        self._sent = np.empty(capacity, dtype=np.int64)       # stamps of published states
        self._latency = np.empty(capacity, dtype=np.float64)  # ms, one per answered sample
        self._late = np.zeros(capacity, dtype=bool)
        self.sent = self.answered = 0

    def published(self, stamp_ns):
        """The state stamped ``stamp_ns`` was published.

        Parameters
        ----------
        stamp_ns : int
            Its stamp, in wall-clock nanoseconds.
        """
        if self.sent < self._sent.size:
            self._sent[self.sent] = stamp_ns
            self.sent += 1

    def answered_at(self, stamp_ns, now_ns):
        """The answer (controller_state) of the sample stamped ``stamp_ns`` arrived at ``now_ns``.

        It is late if the plant had already sent a newer state.

        Parameters
        ----------
        stamp_ns : int
            The stamp of the state it answers, in nanoseconds.
        now_ns : int
            Its arrival, in wall-clock nanoseconds.
        """
        if self.answered < self._latency.size:
            self._latency[self.answered] = (now_ns - stamp_ns) / 1e6
            self._late[self.answered] = self.sent > 0 and self._sent[self.sent - 1] > stamp_ns
            self.answered += 1

    def summary(self):
        """Period mean/std/max, latency p50/p99/max (ms), late and unanswered shares.

        Returns
        -------
        dict
            ``samples``, ``answered`` and ``nominal_period_ms``; with two samples or more
            ``period_mean_ms``, ``period_std_ms``, ``period_max_ms`` and
            ``samples_per_minute`` (the samples of each whole minute of the run: a drifting rate
            shows there); with answers ``latency_p50_ms``, ``latency_p99_ms``,
            ``latency_max_ms``, ``late``, ``late_fraction`` and ``unanswered_fraction``.
        """
        result = {'samples': self.sent, 'answered': self.answered,
                  'nominal_period_ms': self.period_ms}
        if self.sent > 1:
            sent = self._sent[:self.sent]
            periods = np.diff(sent) / 1e6
            result.update(period_mean_ms=float(periods.mean()),
                          period_std_ms=float(periods.std()), period_max_ms=float(periods.max()))
            # samples in each whole minute of the run: a drifting rate shows here
            minutes = (sent - sent[0]) // 60_000_000_000
            whole = int(minutes[-1])
            result['samples_per_minute'] = np.bincount(minutes, minlength=whole)[:whole].tolist()
        if self.answered:
            latency = self._latency[:self.answered]
            late = int(self._late[:self.answered].sum())
            result.update(latency_p50_ms=float(np.percentile(latency, 50)),
                          latency_p99_ms=float(np.percentile(latency, 99)),
                          latency_max_ms=float(latency.max()), late=late,
                          late_fraction=late / max(self.sent, 1),
                          unanswered_fraction=1.0 - self.answered / max(self.sent, 1))
        return result
