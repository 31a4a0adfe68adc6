"""Hand-computed fixtures for the figures bench/performance_report.py derives.

Run: models/.venv/bin/python -m pytest bench/test_performance_report.py
"""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import performance_report as pr  # noqa: E402


def run(streams, lag_p99, errors=None, failed=0):
    return {"streams": streams, "errors": errors or {}, "streams_failed": failed, "lag_ms": {"p99": lag_p99}}


def test_status_line_parses_to_kb():
    # The script's `mem` line: /proc/PID/status fields joined on one line.
    line = "VmHWM: 327680 kB VmRSS: 307200 kB RssAnon: 204800 kB RssFile: 102400 kB RssShmem: 0 kB "
    assert pr.status_kb(line) == {"VmHWM": 327680, "VmRSS": 307200, "RssAnon": 204800, "RssFile": 102400, "RssShmem": 0}


def test_per_stream_memory():
    # 10 streams, peak 317,440 kB against an idle 307,200 kB: 10,240 kB = 10 MiB over 10 streams,
    # 1 MiB each.
    assert pr.per_stream_mb(317_440, 307_200, 10) == 1.0
    # 100 streams, 51,200 kB more = 50 MiB / 100 = 0.5 MiB.
    assert pr.per_stream_mb(358_400, 307_200, 100) == 0.5
    assert pr.per_stream_mb(1, 0, 0) == 0.0


def test_server_cpu_percent():
    # 2,250 ticks at 100 per second = 22.5 s of CPU over 20 s of wall time: 112.5 % (of one core).
    assert pr.cpu_percent(2250, 100, 20.0) == 112.5
    assert pr.cpu_percent(10, 100, 0.0) == 0.0


def test_kept_up_needs_no_errors_and_a_short_lag():
    assert pr.kept_up(run(100, 469.0))
    assert pr.kept_up(run(100, 1000.0))  # the bound itself passes
    assert not pr.kept_up(run(200, 4844.0))  # a lag growing over the stream
    assert not pr.kept_up(run(10, 300.0, errors={"RESOURCE_EXHAUSTED": 1}, failed=1))


def test_sustained_stops_at_the_first_run_that_fell_behind():
    # 1, 10, 50 keep up, 100 does not, 200 (noise) does: sustained is 50, not 200.
    runs = [run(200, 900.0), run(1, 460.0), run(100, 5000.0), run(10, 470.0), run(50, 480.0)]
    assert pr.sustained(runs) == 50
    assert pr.sustained([run(1, 2000.0)]) == 0
    assert pr.sustained([]) == 0


def test_hours_from_file_stems():
    assert pr.hours_key("step_0.25h") == 0.25
    assert pr.hours_key("authors_16h") == 16.0


def test_ms_rounds_microseconds():
    # 1,234.56 µs = 1.23456 ms, shown to the µs.
    assert pr.ms(1234.56) == "1.235"
