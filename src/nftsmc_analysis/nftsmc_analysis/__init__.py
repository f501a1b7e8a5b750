"""Analysis of the loop's runs: recorded bags and offline traces, reported alike.

    recording   a rosbag2 bag -> RecordedRun (trace, scenario, tuning changes, timing);
                recorded runs side by side
    alignment   the loop's stamped messages joined by stamp into a Trace; loop timing
    report      trace.csv, metrics.json and the paper's figures of a run
    laws        every control law on both examples (docs/comparison.md)
    markdown    generated sections of hand-written markdown documents
"""


class RecordingError(Exception):
    """A bag that cannot be analysed: the message says why, in one line."""


__all__ = ['RecordingError']
