import pathlib

import pytest

from .harness import HostTooBusy, Loop

HERE = pathlib.Path(__file__).parent


def pytest_collection_modifyitems(config, items):
    """Every test here runs once more if (and only if) it failed with HostTooBusy: the host
    broke the loop's timing too often to judge the run (harness.not_converged).  Reruns show
    as R, with their tracebacks (pytest.ini); eight in a suite at most; none under --pdb,
    which the plugin refuses to combine with reruns."""
    if config.option.usepdb:
        return
    for item in items:
        if HERE in item.path.parents:
            item.add_marker(pytest.mark.flaky(reruns=1, only_rerun=[HostTooBusy]))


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
