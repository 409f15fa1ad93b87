"""Where lab and calibration samples run (lab/run.py ``SampleRunner``): in this process or on
Dask, by the workers, scheduler and samples asked for."""
from granfrag.lab.run import SampleRunner


def test_one_sample_a_map_runs_in_this_process_unless_dask_is_asked_for():
    assert SampleRunner(workers=0).in_process
    assert SampleRunner(runs=1).in_process  # nothing to spread: all threads here
    assert not SampleRunner(runs=16).in_process
    assert not SampleRunner(workers=2, runs=1).in_process  # asked for
    assert not SampleRunner(workers=0, scheduler="tcp://127.0.0.1:8786").in_process


def test_an_empty_scheduler_address_is_none_and_closing_an_unused_runner_does_nothing():
    runner = SampleRunner(scheduler="")
    assert runner.scheduler is None
    with runner:
        pass
    assert runner._client is None
