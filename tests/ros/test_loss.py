"""InjectedLoss: the share it drops, its count, and a live change of the rate."""
import pytest

from nftsmc_ros.loss import InjectedLoss


@pytest.mark.parametrize('rate', [0.05, 0.3, 0.7])
def test_drops_about_the_share_asked_and_counts_each(rate):
    loss = InjectedLoss(rate, seed=1)
    dropped = sum(loss.drop() for _ in range(20000))
    assert dropped == loss.dropped
    assert abs(dropped / 20000 - rate) < 0.02


def test_rate_zero_drops_nothing_and_a_live_change_takes_effect():
    loss = InjectedLoss(0.0, seed=2)
    assert not any(loss.drop() for _ in range(1000))
    loss.rate = 0.5
    assert 400 < sum(loss.drop() for _ in range(1000)) < 600


def test_following_takes_the_drop_rate_and_its_live_changes():
    class Params:                      # the part of LiveParameters it uses
        values = {'drop_rate': 0.25, 'drop_seed': 3}
        callbacks = []

        def on_change(self, callback):
            self.callbacks.append(callback)
    params = Params()
    loss = InjectedLoss.following(params)
    assert loss.rate == 0.25
    for callback in params.callbacks:
        callback({'drop_rate': 0.0})
    assert loss.rate == 0.0 and not any(loss.drop() for _ in range(100))
