"""The observer's step as the controller completes it, and what the controller tells of its
observer fallback: ROS-free, in samples."""
from collections import namedtuple

from nftsmc_controller.twin import ObserverTwin
from nftsmc_core import params as schema
from nftsmc_core.observer import TSMObserver
from nftsmc_core.plants import example1
from nftsmc_controller.pairing import HELD, WITHOUT, FallbackNotice
from nftsmc_ros.sampling import SampleClock

Previous = namedtuple('Previous', 'z d_hat_f d_hat')     # what an Estimate message carries


def observer_config(**changes):
    """The parameters an observer node publishes on ``config``: its own."""
    own = {spec.name for spec in schema.specs_for('observer')}
    return {k: v for k, v in {**schema.for_example(1), **changes}.items() if k in own}


def test_no_twin_until_a_valid_config_of_the_same_model_came():
    twin = ObserverTwin(example1(), 'example1')
    assert not twin.ready
    assert twin.configure(observer_config(model='example2')).startswith(
        "the observer runs model 'example2'")
    assert not twin.ready
    assert twin.configure(observer_config(p0=9, q0=5)).startswith('ignoring a config message')
    assert not twin.ready
    assert twin.configure(observer_config()) is None and twin.ready
    assert twin.forget('not JSON') == 'ignoring a config message: not JSON'
    assert not twin.ready


def test_the_completed_step_is_the_observers_own_to_the_bit():
    plant, p = example1(), schema.for_example(1)
    observer = TSMObserver(plant, schema.observer_params(p))
    x0, x1, u, ts = (0.3, -0.2, 0.1), (0.31, -0.19, 0.12), 0.7, 1e-3
    observer.reset(x0[2])
    before = observer.estimate(0.0, x0, ts)
    observer.update(u)
    twin = ObserverTwin(plant, 'example1')
    twin.configure(observer_config())
    completed = twin.complete(Previous(observer.z, before.d_hat_f, before.d_hat),
                              plant.f(0.0, x0), plant.b(0.0, x0), u, ts, x1, ts)
    own = observer.estimate(ts, x1, ts)
    assert completed == (float(own.d_hat_f), float(own.d_hat_f_dot))


def test_a_changed_observer_gain_reaches_the_twin():
    twin = ObserverTwin(example1(), 'example1')
    twin.configure(observer_config())
    observer = twin.observer
    twin.configure(observer_config(phi_o=0.05))
    assert twin.observer is observer and twin.observer.params['phi_o'] == 0.05


class Pairing:
    """What FallbackNotice reads of an EstimatePairing."""
    fallback = None
    newest = None


MS = 1_000_000


class Told:
    """A logger that keeps (level, text) of each line."""

    def __init__(self, told):
        self.info = lambda text: told.append(('info', text))
        self.warning = lambda text: told.append(('warning', text))


def test_each_change_is_counted_and_told_at_most_once_a_second_of_stamps():
    counted, told = [], []
    notice = FallbackNotice(SampleClock('realtime', 1000.0), counted.append,
                            Told(told))
    pairing = Pairing()
    pairing.newest = (0, object())
    modes = {k: None for k in range(0, 100)}
    modes.update({k: HELD for k in range(100, 110)})
    modes.update({k: None for k in range(110, 120)})       # flaps back within the second
    modes.update({k: WITHOUT for k in range(120, 1200)})
    for k, mode in modes.items():
        pairing.fallback = mode
        notice.update(pairing, k * MS, 10.0)
    assert counted == ['fallbacks'] * 3           # HELD, None, WITHOUT
    assert [(level, text.split(':')[0]) for level, text in told] == [
        ('warning', 'no estimate for 100 periods'),      # at sample 100
        ('warning', 'no estimate for 1100 periods')]     # WITHOUT, a second after
    assert 'holding its last estimate (estimate_hold = 10 periods)' in told[0][1]
    pairing.fallback = None
    notice.update(pairing, 2100 * MS, 10.0)      # a second after the last line
    assert told[-1] == ('info', 'estimates are back: the law uses the observer again, since '
                        '0 periods (1090 samples answered in the fallback)')


def test_a_return_told_late_says_since_when_and_how_many_samples_went_without():
    # back 3 samples after a fallback that was told: the line waits for the second, and
    # says the return was 997 periods before it, after 3 samples without the estimate
    told = []
    notice = FallbackNotice(SampleClock('realtime', 1000.0), lambda name: None,
                            Told(told))
    pairing = Pairing()
    pairing.newest = (0, object())
    for k in range(0, 1101):
        pairing.fallback = WITHOUT if 100 <= k < 103 else None
        notice.update(pairing, k * MS, 10.0)
    assert [level for level, _ in told] == ['warning', 'info']
    assert told[1][1] == ('estimates are back: the law uses the observer again, since 997 '
                          'periods (3 samples answered in the fallback)')
