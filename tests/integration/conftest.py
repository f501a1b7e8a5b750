"""Fixtures of the real-process tests: a Loop of processes, killed with all it started."""
import pytest

from .harness import Loop


@pytest.fixture
def loop(tmp_path):
    """A realtime :class:`Loop`; killed with everything it started at the end of the test."""
    instance = Loop(tmp_path)
    yield instance
    instance.close()


@pytest.fixture
def make_loop(tmp_path):
    """Factory for a Loop of a given mode."""
    loops = []

    def make(mode='realtime'):
        loops.append(Loop(tmp_path, mode))
        return loops[-1]
    yield make
    for instance in loops:
        instance.close()
