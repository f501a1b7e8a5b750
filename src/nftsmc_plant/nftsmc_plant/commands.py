"""Which commands the realtime plant applies, and what it counts of them.  ROS-free: the
node decodes, asks, applies (nftsmc_plant.stepping); tested in samples without rclpy."""

from nftsmc_ros.documents import CONTROLLER_INACTIVE, NO_COMMAND

__all__ = ['CommandAcceptance', 'REFUSED', 'LATE', 'IN_TIME', 'safe_notice']

REFUSED, LATE, IN_TIME = 'refused', 'late', 'in time'


def safe_notice(values, u, t, silent_ms, timeouts):
    """What the plant says when its watchdog applies the safe command at model time ``t``:
    the line to log and the fields of its ``safe`` status.

    Parameters
    ----------
    values : mapping
        The plant's parameters; safe_command and command_timeout are read.
    u : float
        The u it applies now.
    t : float
        The model time.
    silent_ms : float or None
        ms since the last valid command; None if the controller was stopped on purpose.
    timeouts : int
        The watchdog's timeouts so far.

    Returns
    -------
    tuple
        (line, fields).
    """
    safe = values['safe_command']
    if silent_ms is None:
        line = (f'the controller is inactive at t = {t:.3f} s: applying the safe command '
                f'{safe} (u = {u:g})')
        fields = dict(reason=CONTROLLER_INACTIVE, t=t)
    else:
        line = (f'no command for {silent_ms:.1f} ms (command_timeout = '
                f'{values["command_timeout"]:g} periods) at t = {t:.3f} s: applying the safe '
                f'command {safe} (u = {u:g})')
        fields = dict(reason=NO_COMMAND, silent_ms=silent_ms, t=t)
    return line, {**fields, 'safe_command': safe, 'u': u, 'timeouts': timeouts}


class CommandAcceptance:
    """The realtime plant's rules for the commands it is sent.

    A stamped command (the u of ``controller_state``) carries the plant's own time of the
    state it answers, so its age needs no common clock.  It is refused if it is not a
    controller_state (six values), of a foreign frame, from before this run's first
    sample, from the future, or more than ``max_age`` periods old (re-sent after an
    outage; 0: no limit).  A valid one is ``LATE`` if a newer state went out before it
    came (it is applied all the same), else ``IN_TIME``.  A bare command (``command``)
    cannot be judged and answers the newest state sent.

    A sample is *unanswered* if no valid command answered it or a newer one before the
    next went out (late or lost); counted once a valid command came in the run.

    Stamps and ``now`` are ns of the plant's ROS clock.

    Parameters
    ----------
    rate_hz : float
        The plant's sample rate: a period is ``1 / rate_hz`` s.
    frame_id : str
        The frame of the loop's messages.
    """

    def __init__(self, rate_hz, frame_id):
        self.rate_hz = rate_hz
        self.frame_id = frame_id
        self.reset()

    def reset(self):
        """A new run: its first sample is still to go out."""
        self.first_ns = None          # stamp of the run's first sample
        self.last_sent_ns = None      # stamp of the newest sample sent
        self.answered_ns = None       # stamp of the newest sample a valid command answered

    def sent(self, stamp):
        """Sample ``stamp`` goes out.  Returns True if the sample before went unanswered."""
        if self.first_ns is None:
            self.first_ns = stamp
        unanswered = self.answered_ns is not None and self.answered_ns < self.last_sent_ns
        self.last_sent_ns = stamp
        return unanswered

    def judge(self, stamp, frame_id, size, now, max_age):
        """REFUSED, LATE or IN_TIME for a stamped command of ``size`` values, come ``now``."""
        if size != 6 or frame_id != self.frame_id or self.first_ns is None \
                or stamp < self.first_ns or stamp > now \
                or (max_age and (now - stamp) * self.rate_hz > max_age * 1e9):
            return REFUSED
        return LATE if stamp < self.last_sent_ns else IN_TIME

    def answered(self, stamp=None):
        """A valid command for sample ``stamp`` was applied (None: a bare command, which
        answers the newest sample sent)."""
        stamp = self.last_sent_ns if stamp is None else stamp
        if stamp is not None:
            self.answered_ns = (stamp if self.answered_ns is None
                                else max(self.answered_ns, stamp))
