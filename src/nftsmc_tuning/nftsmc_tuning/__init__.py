"""Robust auto-tuning of the NFTSMC and TSM-observer gains on the batch simulator.

ROS-free; the ``nftsmc tune`` verb calls :func:`.tuner.tune`.

    space        the tuned gains and their bounds
    uncertainty  the uncertainty set: x(0) spread, disturbance phase, f and b scale factors
    objective    one candidate scored on a vectorised Monte-Carlo batch (objectives, constraints)
    study        the Optuna study (CMA-ES, NSGA-II), generation by generation on an executor
    executors    where candidates are evaluated: this process, or Dask distributed
    report       report.md and its figures
    tuner        one tuning run from its options to its files (TuneOptions, tune, TuneResult)
"""


class TuningError(Exception):
    """A tuning request that cannot be carried out; the message says why, in one line."""


__all__ = ['TuningError']
