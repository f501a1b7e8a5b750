"""PlantRun: the plant's state and the phase of its run, in samples (ROS-free: no processes,
no clock)."""
import pytest

from nftsmc_core.plants import example1
from nftsmc_core.sim import rk4_zoh
from nftsmc_plant.run import ENDED, PAUSED, RUNNING, WAITING, PlantRun
from nftsmc_ros.documents import RESUMED, RUN_STARTS

MS = 1_000_000
X0 = (-1.0, 1.5, 1.0)


def test_the_first_sample_starts_the_run_and_model_time_counts_from_it():
    run = PlantRun(example1(), X0, 2 * MS)
    assert run.phase == WAITING and not run.running and run.x == X0
    t, event = run.clock_in(7 * MS)
    assert (t, event) == (0.0, ('running', {'reason': RUN_STARTS, 'first_stamp': 7 * MS}))
    assert run.phase == RUNNING and run.running
    assert run.clock_in(9 * MS) == (pytest.approx(0.002), None)     # within the run: no event


def test_a_paused_run_resumes_one_period_after_its_last_sample():
    run = PlantRun(example1(), X0, 2 * MS)
    assert run.pause() is None                           # nothing went out yet
    for k in range(3):
        run.clock_in(k * 2 * MS)
        run.published_sample(k * 2 * MS)
    assert run.pause() == ('paused', {'t': 0.004, 'last_stamp': 4 * MS})
    assert run.phase == PAUSED and not run.running
    t, event = run.clock_in(100 * MS)                  # activated much later
    assert t == pytest.approx(0.006)                     # one period after 0.004
    assert event == ('running', {'reason': RESUMED, 'first_stamp': 100 * MS, 't': t})
    assert run.running


def test_a_re_sent_sample_is_not_counted_again_and_the_end_says_how_many():
    run = PlantRun(example1(), X0, MS)
    for stamp in (0, 1 * MS, 1 * MS, 2 * MS):            # a lockstep re-send of sample 1
        run.published_sample(stamp)
    assert run.end(unanswered=0) == ('ended', {'samples': 3, 'unanswered': 0})
    assert run.phase == ENDED and run.pause() is None


def test_the_state_moves_only_through_its_methods_and_a_restart_starts_afresh():
    model = example1()
    run = PlantRun(model, X0, MS)
    run.hold(0.5)
    run.integrate(0.001, 10, 0.001)
    assert run.x == rk4_zoh(model, 0.0, X0, 0.5, 0.001, 10) and run.t == 0.001
    run.move(0.002, (0.0, 0.0, 0.0))
    assert (run.t, run.x, run.u) == (0.002, (0.0, 0.0, 0.0), 0.5)
    old = run.id
    run.clock_in(5 * MS)
    run.published_sample(5 * MS)
    run.restart((1.0, 0.0, 0.0))
    assert (run.x, run.t, run.u, run.published, run.phase) == ((1.0, 0.0, 0.0), 0.0, 0.0, 0,
                                                               WAITING)
    assert run.id != old and run.start_ns is None and run.last_stamp is None
