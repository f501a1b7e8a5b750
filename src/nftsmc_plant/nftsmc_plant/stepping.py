"""How the plant node steps its model: on its timer (realtime) or on each command (lockstep).

:class:`~nftsmc_plant.plant_node.PlantNode` makes one of these when configured, from
``mode``; each creates the subscriptions and the timer it needs and drives the node's
:class:`~nftsmc_plant.run.PlantRun`: the u it holds, its x and t (realtime through
:class:`~nftsmc_plant.motion.AheadMotion`, lockstep with :meth:`PlantRun.integrate`;
docs/theory.md §5), publishing the events it returns.
"""
import json
import math

from rosgraph_msgs.msg import Clock as ClockMessage

from nftsmc_core.watchdog import CommandWatchdog
from nftsmc_ros import cdr, documents, interface
from nftsmc_ros.diagnostics import ERROR, LATE_LIMIT, OK, WARN
from nftsmc_ros.sampled_node import decoded
from nftsmc_ros.timing import PlantTiming

from .commands import LATE, REFUSED, CommandAcceptance, safe_notice
from .motion import AheadMotion
from .run import PAUSED

__all__ = ['RealtimeStepping', 'LockstepStepping', 'RESEND_AFTER']

RESEND_AFTER = 0.5   # s of steady time without the awaited command before re-sending a sample


class RealtimeStepping:
    """Each period of the ROS clock: integrate up to now with the held u, publish the sample.

    The model between ticks, with the interval after a command integrated ahead, is
    :class:`~nftsmc_plant.motion.AheadMotion`; the commands, their acceptance and the
    watchdog, :class:`RealtimeCommands`.  Counted for ``/diagnostics``: samples
    ``unanswered``, commands ``late``, ``refused`` and ``garbled``, ``timeouts`` of the
    watchdog.
    """

    COUNTS = ('garbled', 'refused', 'late', 'unanswered', 'timeouts')
    FAULTS = ('garbled', 'refused')
    clock_pub = None     # sim time is lockstep's

    def __init__(self, node):
        self.node, self.run = node, node.run
        p = node.params.values
        self.next_tick_ns = None      # predicted ROS time of the next tick
        self.motion = AheadMotion(node.model, node.rate_hz, p['substeps'])
        self.timing = PlantTiming(node.rate_hz) if p['timing_stats'] else None
        self.commands = RealtimeCommands(node, self)
        self.command_topic = self.commands.topic
        self.command_subscription = self.commands.subscription
        node.create_timer(node.period, node.when_active(self.on_tick))
        node.params.on_change(self._on_change)

    def _on_change(self, values):
        self.motion.substeps = values['substeps']
        self.motion.drop()

    def restart(self):
        """A new run (the node restarted its PlantRun): its first tick is t = 0 and announces
        it (plant_status ``run starts``, a new id and first stamp); a command for a state of
        the old run is refused as from before this run, and the watchdog waits for the
        first command again."""
        self.next_tick_ns = None
        self.commands.reset()
        self.motion.drop()

    def activate(self):
        """Activated: the run goes on at the next tick (:meth:`clock_in`)."""

    def pause(self):
        """Deactivated: no sample goes out until activated again; the model stops at the last
        one, and the run resumes one period after it (plant_status ``paused``)."""
        self.node.publish_event(self.run.pause())

    def controller_stopped(self):
        """The controller left ``active``: the safe command from the next sample."""
        if self.run.start_ns is not None:
            self.commands.watchdog.stop()

    def clock_in(self):
        """Clock the run in now: (now, t) on the plant's clock, publishing the status that
        starts (resumes) the run at its first instant (the first after a pause): a restart
        that no gap in the stamps shows is told by this (observer, controller)."""
        now = self.node.now_ns()
        t, event = self.run.clock_in(now)
        if event is not None:
            self.next_tick_ns = None
            self.node.publish_event(event)
        return now, t

    def advance_to(self, t):
        """The run's x at model time ``t``, the held u acting until then."""
        run = self.run
        run.move(*self.motion.advance(run.t, run.x, run.u, t))

    def integrate_ahead(self):
        """After a command: the state at the next tick, with the u just applied."""
        if self.next_tick_ns is not None:
            run = self.run
            self.motion.integrate_ahead(run.t, run.x, run.u, run.time_of(self.next_tick_ns))

    def on_tick(self):
        node = self.node
        if node.run_done.done() or not node.loop_connected():
            return
        now, t = self.clock_in()
        self.advance_to(t)
        self.next_tick_ns = now + self.run.period_ns
        safe = self.commands.sending(now, t)
        node.publish_sample(now)
        if self.timing is not None:
            self.timing.published(now)
        node.params.applied(now)         # a change acts from this sample on
        if safe is not None:
            # after the sample: the interval up to it ran on the old u, which the observer
            # integrates on this sample, and on the safe u from the next
            node.publish_status('safe', **safe)
        duration = node.params.values['duration']
        if duration and t >= duration:
            node.get_logger().info(f'realtime run of {duration:g} s done')
            summary = None
            if self.timing is not None:
                summary = self.timing.summary()
                node.get_logger().info(f'timing at the plant: {json.dumps(summary)}')
            node.end_run(t=t, timing=summary, dropped_commands=node.loss.dropped,
                         refused_commands=self.commands.refused)

    def assess(self, figures):
        watchdog = self.commands.watchdog
        if watchdog.safe:
            return (WARN, 'controller inactive') if watchdog.stopped else (ERROR, (
                f'safe command {self.node.params.values["safe_command"]} applied: no command'))
        if self.run.phase == PAUSED:
            return OK, 'paused (inactive)'
        behind = figures['unanswered']        # late or lost: no command before the next
        if behind > LATE_LIMIT * max(figures['samples'], 1):
            share = behind / max(figures['samples'], 1)
            return WARN, (f'the rate does not hold: {share:.1%} of the last second\'s samples '
                          f'not answered before the next at {self.node.rate_hz:g} Hz')
        return OK, f'{self.node.rate_hz:g} Hz held'

    def diagnostic_extra(self):
        return {'safe': self.commands.watchdog.safe, 'u': self.run.u}


class RealtimeCommands:
    """The realtime plant's commands: applied the moment they arrive and held (ZOH).

    By default (``command_source: stamped``) a command is the u of the controller's
    ``controller_state``; ``command_source: bare`` takes ``command``.  Which are applied,
    and which counted late, refused or unanswered, is
    :class:`~nftsmc_plant.commands.CommandAcceptance`; the safe command after
    ``command_timeout`` samples without a valid one,
    :class:`~nftsmc_core.watchdog.CommandWatchdog` (the offline replay's too).  This class
    wires them to the topics, the log and ``plant_status``.
    """

    def __init__(self, node, stepping):
        self.node, self.stepping = node, stepping
        p = node.params.values
        self.acceptance = CommandAcceptance(node.rate_hz, interface.FRAME_ID)
        self.watchdog = CommandWatchdog(p['command_timeout'])
        stamped = p['command_source'] == 'stamped'
        self.topic = interface.CONTROLLER_STATE if stamped else interface.COMMAND
        self.subscription = node.create_subscription(
            interface.TwistStamped if stamped else interface.Float64, self.topic,
            self.on_stamped_command if stamped else self.on_command, node.qos, raw=True)
        if stepping.timing is not None and not stamped:    # the latency of each answer
            node.create_subscription(interface.TwistStamped, interface.CONTROLLER_STATE,
                                     self.on_controller_state, node.qos, raw=True)
        self.refused = 0              # stamped commands refused: too old, foreign or garbage
        self.last_command_ns = None   # ROS time of the last valid command
        node.params.on_change(self._on_change)

    def _on_change(self, values):
        self.watchdog.timeout = values['command_timeout']

    def reset(self):
        self.last_command_ns = None
        self.acceptance.reset()
        self.watchdog.reset()

    def sending(self, now, t):
        """Sample ``now`` (model time ``t``) is about to go out: the watchdog's turn.
        Returns the fields of the ``safe`` status to publish after it, or None."""
        node, watchdog = self.node, self.watchdog
        safe = None
        if watchdog.send():
            p, run = node.params.values, self.stepping.run
            if p['safe_command'] == 'zero':
                run.hold(0.0)
            silent_ms = None if watchdog.stopped else (now - self.last_command_ns) / 1e6
            line, safe = safe_notice(p, run.u, t, silent_ms, watchdog.timeouts)
            if watchdog.stopped:
                node.get_logger().info(line)
            else:
                node.stats.count('timeouts')
                node.get_logger().warning(line)
        # the sample before got no command; not a fault while the controller is inactive
        if self.acceptance.sent(now) and not self.watchdog.stopped:
            node.stats.count('unanswered')
        return safe

    def on_controller_state(self, data):
        message = decoded(self.node, data)
        if message is not None:
            self.stepping.timing.answered_at(message[0], self.node.now_ns())

    def on_stamped_command(self, data):
        """u of the controller's controller_state, if it answers one of this plant's recent
        states (CommandAcceptance.judge)."""
        node = self.node
        if node.run_done.done() or node.loss.drop():
            return
        now = node.now_ns()
        try:
            stamp, frame_id, values = interface.decode(data)
        except ValueError:
            stamp, verdict = None, 'garbled'
        else:
            verdict = self.acceptance.judge(stamp, frame_id, len(values), now,
                                            node.params.values['command_max_age'])
        if self.stepping.timing is not None and stamp is not None:
            self.stepping.timing.answered_at(stamp, now)
        if verdict in ('garbled', REFUSED):
            node.stats.count(verdict)
            self.refused += 1
        else:
            if verdict == LATE:
                node.stats.count('late')        # a newer state went out before it came
            if self.apply(values[0]):
                self.acceptance.answered(stamp)

    def on_command(self, data):
        node = self.node
        if node.run_done.done() or node.loss.drop():
            return
        u = decoded(node, data, interface.decode_command)
        if u is not None and self.apply(u):
            self.acceptance.answered()              # a bare command answers the newest

    def apply(self, u):
        """Apply a command from now on (ZOH), unless it is NaN/Inf; a valid one feeds the
        watchdog and lifts the safe command.  True if it was applied."""
        node, stepping = self.node, self.stepping
        if not math.isfinite(u):
            node.stats.count('refused')
            return False
        if stepping.run.running:
            now, t = stepping.clock_in()
            stepping.advance_to(t)                  # the old u acted until now
            self.last_command_ns = now
            if self.watchdog.command():
                node.get_logger().info(f'commands are back at t = {t:.3f} s: safe command '
                                       'lifted')
                node.publish_status('running', reason=documents.COMMANDS_BACK, t=t,
                                    timeouts=self.watchdog.timeouts)
        stepping.run.hold(u, node.params.values['u_limit'])
        stepping.integrate_ahead()
        return True


class LockstepStepping:
    """Sample k is published with ``/clock`` at its nominal time; the plant steps one period
    when the controller_state of sample k comes, and re-sends sample k while it does not.

    The clock never goes back: a new run (x0 set) starts two samples after the one whose
    command was awaited, its model time at 0 again.  The skipped sample tells observer and
    controller that a run starts there (within a run lockstep stamps are consecutive), and
    a command or estimate of the old run still in flight bears a stamp of the old run only.
    Each run's first sample is announced on ``plant_status`` (``run starts``, its id and
    ``first_stamp``), as in realtime.
    """

    refused = 0      # a command for another sample is not the awaited one: ignored, uncounted
    COUNTS = ('garbled', 'refused', 'resent')
    FAULTS = ('garbled', 'refused')

    def __init__(self, node):
        self.node, self.run = node, node.run
        self.k = 0                    # the sample awaiting its command
        self.first_k = 0              # the run's first sample: model time 0
        # a writer's history, as every loop topic's: a reader that lags gets it all re-sent
        self.clock_pub = node.create_publisher(ClockMessage, '/clock', node.publisher_qos)
        self.command_topic = interface.CONTROLLER_STATE
        self.command_subscription = node.create_subscription(
            interface.TwistStamped, interface.CONTROLLER_STATE, node.when_active(self.on_command),
            node.qos, raw=True)
        self.last_sent = None         # steady time sample k was last sent
        node.create_timer(0.01, node.when_active(self.resend), clock=node.steady)

    def restart(self):
        """A new run (the node restarted its PlantRun): if the old one had begun, it starts two
        samples on, sent now; the command still awaited for the old sample is then ignored
        as not the awaited one."""
        if self.last_sent is None or self.node.run_done.done():
            return                    # nothing sent yet: the run starts at sample k
        self.k += 2
        self.first_k = self.k
        if not self.node.active:
            self.last_sent = None     # sent, and announced, once activated (resend)
            return
        self.last_sent = self.node.steady.now().nanoseconds
        self.announce()
        self.publish()

    def activate(self):
        """Activated: the awaited sample goes out again at once, if the run had begun."""
        if self.last_sent is not None and not self.node.run_done.done():
            self.last_sent = self.node.steady.now().nanoseconds
            self.publish()

    def pause(self):
        """Deactivated: nothing goes out, and the awaited command is ignored, until activated
        (the clock is the plant's samples: it stops too)."""

    def controller_stopped(self):
        """The controller left ``active``: lockstep waits for its command (nothing else
        reproduces the offline run)."""

    def sample_ns(self, k):
        return round(k * 1e9 / self.node.rate_hz)

    def announce(self):
        self.node.publish_status('running', reason=documents.RUN_STARTS,
                                 first_stamp=self.sample_ns(self.first_k))

    def resend(self):
        """Send sample k once someone listens; re-send it if its command does not come."""
        now = self.node.steady.now().nanoseconds
        if self.last_sent is None:
            if not self.node.loop_connected():
                return
            self.announce()
        elif now - self.last_sent < RESEND_AFTER * 1e9:
            return
        else:
            self.node.stats.count('resent')
        self.last_sent = now
        self.publish()

    def publish(self):
        stamp_ns = self.sample_ns(self.k)
        self.clock_pub.publish(cdr.encode_clock(stamp_ns))      # serialized, as every loop topic
        self.node.publish_sample(stamp_ns)

    def on_command(self, data):
        node = self.node
        message = decoded(node, data)
        if message is None:
            return
        stamp, _, values = message
        if node.run_done.done() or self.last_sent is None \
                or stamp != self.sample_ns(self.k) or len(values) != 6:
            return                              # not the command of the awaited sample
        controller_state = interface.read_controller_state(values)
        if controller_state is None:
            node.stats.count('refused')     # non-finite
            return
        node.params.applied(stamp)              # a change acts from this sample's interval
        run = self.run
        run.hold(controller_state.u, node.params.values['u_limit'])
        steps = self.k - self.first_k           # of this run
        duration = node.params.values['duration']
        if duration and steps * node.period >= duration - 0.5 * node.period:
            node.get_logger().info(f'lockstep run of {duration:g} s done ({steps} steps)')
            node.end_run(t=run.t)
            return
        run.integrate(node.period, node.params.values['substeps'], (steps + 1) * node.period)
        self.k += 1
        self.last_sent = node.steady.now().nanoseconds
        self.publish()

    def assess(self, figures):
        if figures['resent']:
            return WARN, f'{figures["resent"]} samples re-sent: a command did not come ' \
                f'within {RESEND_AFTER:g} s'
        return OK, f'{figures["samples"]} steps in the last second'

    def diagnostic_extra(self):
        return {'step': self.k - self.first_k}
