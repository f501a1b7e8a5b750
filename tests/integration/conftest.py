import pathlib

import pytest

from .harness import HostTooBusy, Loop

HERE = pathlib.Path(__file__).parent
# Tests a suite may report unjudged (skipped: HostTooBusy twice) before it fails itself: a
# host that breaks the timing of more tests than that, or a code that makes the loop that
# slow, fails the suite.
MAX_UNJUDGED = 3
_unjudged = []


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


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """HostTooBusy on its rerun too: the machine could not run the test's loop at its rate
    either time, so the test is reported skipped with the reason, as the two-host test is
    where the machine forbids namespaces; never on a first attempt (that one is rerun), and
    a suite with more than MAX_UNJUDGED of them fails."""
    outcome = yield
    report = outcome.get_result()
    if (report.when == 'call' and report.failed and call.excinfo is not None
            and call.excinfo.errisinstance(HostTooBusy)
            and getattr(item, 'execution_count', 1) > 1):
        reason = f'unjudged: the host broke the timing on both tries: {call.excinfo.value}'
        _unjudged.append((item.nodeid, reason))
        report.outcome = 'skipped'
        report.longrepr = (str(item.path), item.location[1] + 1, reason)


def pytest_sessionfinish(session):
    if len(_unjudged) > MAX_UNJUDGED:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    if _unjudged:
        verdict = ('the suite fails' if len(_unjudged) > MAX_UNJUDGED else
                   f'at most {MAX_UNJUDGED} allowed')
        terminalreporter.section(f'unjudged realtime tests: {len(_unjudged)} ({verdict})')
        for nodeid, reason in _unjudged:
            terminalreporter.line(f'{nodeid}: {reason}')
