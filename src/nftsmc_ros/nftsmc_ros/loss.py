"""Fault injection: a lossy link, simulated at the receiving node.

Parameter ``drop_rate``: each loop message a node receives (state, estimate,
command) is discarded on arrival with that probability, independently — the
loss a best-effort link shows under interference.  Used by the message-loss
tests and ``bash scripts/bench.sh loss``; 0 (nothing dropped) in normal use.
``drop_seed`` makes the draws repeatable (the deterministic tests lose the same
messages every run).
"""
import random

__all__ = ['InjectedLoss']


class InjectedLoss:
    """Discards each loop message a node receives with probability ``rate``, independently.

    Parameters
    ----------
    rate : float, optional
        The probability (``drop_rate``); 0.0, the default, drops nothing.
    seed : int or None, optional
        The seed of the draws (``drop_seed``), so a lossy run can be repeated; None, the
        default: a fresh seed.

    Attributes
    ----------
    rate : float
        The probability; may be changed live.
    dropped : int
        The messages discarded so far.
    """

    def __init__(self, rate=0.0, seed=None):
        self.rate = rate              # may be changed live
        self.dropped = 0
        self._random = random.Random(seed)

    @classmethod
    def following(cls, params):
        """The loss at the ``drop_rate`` of a node's LiveParameters, changed with it.

        Parameters
        ----------
        params : LiveParameters
            The node's parameters; ``drop_seed`` 0 draws a fresh seed.

        Returns
        -------
        InjectedLoss
            The loss, its ``rate`` set on each accepted change.
        """
        loss = cls(params.values['drop_rate'], params.values['drop_seed'] or None)
        params.on_change(lambda values: setattr(loss, 'rate', values['drop_rate']))
        return loss

    def drop(self):
        """True if the message just received is to be discarded (and counted).

        Returns
        -------
        bool
            True with probability ``rate``; then ``dropped`` goes up by one.
        """
        if self.rate and self._random.random() < self.rate:
            self.dropped += 1
            return True
        return False
