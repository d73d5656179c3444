"""Results are never torn, duplicated, mixed or lost: Ctrl-C, full disks, concurrent runs.

- Ctrl-C (SIGINT) at random moments of a run writing its results, with the pythonfmu
  backend so that the signal often lands inside an FMU's Python code: exit 130, one line,
  every row once, time increasing, the case's status ``interrupted`` — never reported as
  an FMU failure.
- A disk that fills up (an injected ``os.write`` failing with ENOSPC after a budget) or
  refuses writes (EROFS): one line naming the file; the CSV ends with its last complete
  block; the directory is committed with what was computed.
- Two runs (or sweeps) into one directory at once: the second is refused in one line
  naming the first's pid; the first completes untouched.
- A sweep killed while appending to ``runs.jsonl``: ``--resume`` drops the torn last line
  (one warning line) and completes the table.
- Command-line numbers: timeouts, workers, seeds and sweep sizes out of range are one-line
  errors with exit 2.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from twodof.errors import ConfigError, ResultWriteError
from twodof.results.safe_files import DirectoryLock, append_block, read_jsonl

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "qube_pd_step.toml"

pytestmark = pytest.mark.fmu


def _long_scenario(tmp_path: Path, stop: float = 60.0, backend: str = "python") -> Path:
    """Write the QUBE PD step for ``stop`` seconds of simulated time (500 steps a second)."""
    text = SCENARIO.read_text().replace("stop_time = 0.6", f"stop_time = {stop}", 1)
    text = text.replace("[simulation]", f'[simulation]\nbackend = "{backend}"', 1)
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def _interruptible() -> None:
    """Give the child Python's own SIGINT handling, whatever the test run inherited.

    A test run started in the background of a non-interactive shell (``cmd &``, as CI
    scripts may) ignores SIGINT, and so would its children: Ctrl-C would never arrive.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _twodof(*args: str, fmu_dir: Path) -> subprocess.Popen:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    return subprocess.Popen([sys.executable, "-m", "twodof", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interruptible)


def _rows_are_clean(csv: Path) -> pd.DataFrame:
    """Every row once, time strictly increasing within each case, no torn line."""
    text = csv.read_text()
    assert text.endswith("\n")
    frame = pd.read_csv(csv)
    for _, rows in frame.groupby("case", sort=False):
        t = rows["time"].to_numpy()
        assert (t[1:] > t[:-1]).all(), "time goes back: rows duplicated"
    return frame


@pytest.mark.parametrize("delay", [0.8, 1.5, 2.2, 3.1])
def test_ctrl_c_stops_cleanly_at_any_moment(delay: float, fmu_dir: Path,
                                            tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _twodof("run", str(_long_scenario(tmp_path, stop=600.0)), "--out", str(out),
                   "--quiet", fmu_dir=fmu_dir)
    time.sleep(delay)  # python start-up, checks, then stepping and writing blocks
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "Fatal" not in stderr and "FMU" not in stderr
    lines = stderr.strip().splitlines()
    assert lines[-1] == "twodof: interrupted"
    if not (out / "metrics.json").exists():  # stopped before the first case began
        return
    metrics = json.loads((out / "metrics.json").read_text())
    statuses = [metrics.get(f"{case}.status") for case in ("pd", "pd_retuned")]
    # the cases before the interrupted one completed; none after it ran
    assert statuses in (["interrupted", None], ["completed", "interrupted"]), statuses
    frame = _rows_are_clean(out / "timeseries.csv")
    ran = ["pd"] if statuses[1] is None else ["pd", "pd_retuned"]
    assert list(dict.fromkeys(frame["case"])) == ran


def test_two_runs_into_one_directory_the_second_is_refused(fmu_dir: Path,
                                                           tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = _twodof("run", str(_long_scenario(tmp_path, stop=20.0)), "--out", str(out),
                    "--quiet", fmu_dir=fmu_dir)
    lock = out.parent / ".out.lock"
    for _ in range(200):  # until the first run holds the directory
        if lock.exists() and lock.read_text().strip() == str(first.pid):
            break
        time.sleep(0.05)
    second = _twodof("run", str(SCENARIO), "--out", str(out), "--quiet", fmu_dir=fmu_dir)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 2
    assert err.strip() == (f"twodof: error: --out = '{out}': another twodof run (pid "
                           f"{first.pid}) is writing into this directory; wait for it to "
                           f"finish or choose another")
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    frame = _rows_are_clean(out / "timeseries.csv")
    assert list(dict.fromkeys(frame["case"])) == ["pd", "pd_retuned"]  # whole, unmixed


def test_a_lock_dies_with_its_holder(tmp_path: Path) -> None:
    code = ("import sys, time; from pathlib import Path; from twodof.results.safe_files import "
            "DirectoryLock; DirectoryLock(Path(sys.argv[1])).acquire(); print('held', "
            "flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "d")],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    with pytest.raises(ConfigError, match=rf"another twodof run \(pid {holder.pid}\)"):
        DirectoryLock(tmp_path / "d").acquire()
    holder.kill()  # kill -9: no cleanup code runs
    holder.wait()
    with DirectoryLock(tmp_path / "d"):  # the kernel released it
        pass


def test_a_full_disk_keeps_every_complete_block(fmu_dir: Path, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import twodof.results.safe_files as safe_files
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.runner import run_scenario

    budget = {"bytes": 3_000_000}  # the disk fills up in the middle of the first case
    real_write = os.write

    def write(fd: int, data: bytes | memoryview) -> int:
        if budget["bytes"] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), budget["bytes"])
        budget["bytes"] -= n
        return real_write(fd, bytes(data[:n]))  # a short write first, then ENOSPC

    monkeypatch.setattr(safe_files.os, "write", write)
    scenario = load_scenario(_long_scenario(tmp_path, stop=120.0, backend="native"), fmu_dir)
    out = tmp_path / "out"
    with pytest.raises(ResultWriteError) as info:
        run_scenario(scenario, out)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"cannot write the results to {out.parent}")
    assert "No space left on device (the file ends with the last complete block)" in message
    # the directory was committed with the rows that fit, cut at a block boundary
    frame = _rows_are_clean(out / "timeseries.csv")
    assert 0 < len(frame) < 60001
    assert len(frame) % 16384 == 0  # whole blocks of the master's sink


def test_a_read_only_directory_is_one_line(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    import twodof.results.safe_files as safe_files

    def refuse(*args: object, **kwargs: object) -> int:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(safe_files.os, "open", refuse)
    with pytest.raises(ResultWriteError, match=r"cannot write the results to .*x.csv: "
                                               r"Read-only file system$"):
        append_block(tmp_path / "x.csv", "1,2\n")
    with pytest.raises(ConfigError, match=r"cannot use this directory: Read-only file system"):
        DirectoryLock(tmp_path / "out").acquire()


def test_a_torn_sweep_log_is_resumed(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = ["sweep", str(SCENARIO), "--case", "pd", "--vary", "controller.Kp=5:7:4",
            "--workers", "1", "--out", str(out), "--quiet"]
    proc = _twodof(*args, fmu_dir=fmu_dir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    log = out / "runs.jsonl"
    lines = log.read_text().splitlines()
    # a sweep killed while writing its third row: two rows and half of the third
    log.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    rows, torn = read_jsonl(log)
    assert torn and [r["run"] for r in rows] == [0, 1]
    log.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    proc = _twodof(*args, "--resume", fmu_dir=fmu_dir)
    out_text, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert err.strip() == f"twodof: {log}: dropped a torn last line (its run is done again)"
    assert "4 runs (2 resumed), 0 failed" in out_text
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["run"]) == [0, 1, 2, 3]
    assert [json.loads(x)["run"] for x in log.read_text().splitlines()] == [0, 1, 2, 3]
    # damage before the last line is not guessed at
    log.write_text("{\n" + log.read_text())
    proc = _twodof(*args, "--resume", fmu_dir=fmu_dir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2
    assert "runs.jsonl: line 1 is damaged" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(("args", "message"), [
    (["run", "--timeout", "-1"], "--timeout = -1.0: must be a finite number > 0"),
    (["run", "--timeout", "nan"], "--timeout = nan: must be a finite number > 0"),
    (["sweep", "--case", "pd", "--vary", "controller.Kp=5:7:3", "--workers", "0"],
     "--workers = 0: must be >= 1 (leave it out for one worker per core)"),
    (["sweep", "--case", "pd", "--vary", "controller.Kp=5:7:3", "--seed", "-1"],
     "--seed = -1: must be an integer in [0, 2**63)"),
    (["sweep", "--case", "pd", "--vary", "controller.Kp=0:1:200000000"],
     "a grid of 200000000 points; a sweep runs at most 1000000"),
    (["sweep", "--case", "pd", "--vary", "controller.Kp=0:1:2000",
      "--vary", "controller.Kd=0:1:2000"], "the grid has 4000000 runs (2000 x 2000)"),
])
def test_command_line_numbers_are_checked(args: list[str], message: str, fmu_dir: Path,
                                          tmp_path: Path) -> None:
    command = [args[0], str(SCENARIO), *args[1:], "--out", str(tmp_path / "o")]
    proc = _twodof(*command, fmu_dir=fmu_dir)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err


def _children(pid: int) -> list[int]:
    """Return the pids of a process's children (Linux /proc)."""
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        text = (task / "children").read_text() if (task / "children").exists() else ""
        found += [int(p) for p in text.split()]
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG: Linux")
def test_sweep_workers_die_with_a_killed_sweep(fmu_dir: Path, tmp_path: Path) -> None:
    sweep = _twodof("sweep", str(_long_scenario(tmp_path, stop=600.0)), "--case", "pd",
                    "--vary", "controller.Kp=5:7:4", "--workers", "2", "--out",
                    str(tmp_path / "s"), "--quiet", fmu_dir=fmu_dir)
    workers: list[int] = []
    for _ in range(600):  # the pool starts its workers (spawned interpreters)
        workers = _children(sweep.pid)  # the resource tracker and the workers
        if len(workers) >= 2:
            break
        time.sleep(0.05)
    assert len(workers) >= 2, workers
    time.sleep(1.0)  # they are working
    sweep.kill()  # kill -9: no cleanup code runs in the sweep
    sweep.wait()
    for _ in range(200):
        if not any(_alive(p) for p in workers):
            break
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers), "workers outlived their sweep"


def test_isolate_lets_the_timeout_stop_an_fmu_call_that_never_returns(
        fmu_dir: Path, tmp_path: Path) -> None:
    from faulty_loop import faulty_scenario_file

    # the native fault injector sleeps an hour inside fmi2DoStep at step 2500
    path = faulty_scenario_file(tmp_path, fmu_dir, "sleep_at_step = 2500, sleep_seconds = "
                                "3600.0", stop=20.0, sensor=fmu_dir / "native" /
                                "FaultInjector.fmu")
    out = tmp_path / "out"
    started = time.monotonic()
    proc = _twodof("run", str(path), "--out", str(out), "--isolate", "--timeout", "5",
                   "--quiet", fmu_dir=fmu_dir)
    _, err = proc.communicate(timeout=300)
    # not an hour: the child was killed at the deadline (the bound only catches a hang)
    assert time.monotonic() - started < 120
    assert proc.returncode == 1
    assert "twodof: error: timed out: still running after 5 s" in err
    assert json.loads((out / "metrics.json").read_text())["base.status"] == "timeout"
    frame = _rows_are_clean(out / "timeseries.csv")
    assert len(frame) in (0, 1024, 2048)  # whole blocks before the hang at row 2500


def test_isolated_runs_give_the_same_results(fmu_dir: Path, tmp_path: Path) -> None:
    from twodof import run

    inside = run(SCENARIO, fmus=fmu_dir, progress=False)
    isolated = run(SCENARIO, fmus=fmu_dir, progress=False, isolate=True)
    pd.testing.assert_frame_equal(inside.timeseries, isolated.timeseries, check_exact=True)
    assert inside.metric_values == isolated.metric_values


def test_a_sweep_with_isolate_stops_a_hung_run_and_completes_the_others(
        fmu_dir: Path, tmp_path: Path) -> None:
    from faulty_loop import faulty_scenario_file

    # run 1 of three hangs an hour inside the native injector's fmi2DoStep at step 50
    path = faulty_scenario_file(tmp_path, fmu_dir, "sleep_at_step = 50", metrics=True,
                                sensor=fmu_dir / "native" / "FaultInjector.fmu")
    out = tmp_path / "sweep"
    started = time.monotonic()
    proc = _twodof("sweep", str(path), "--vary", "sensor.sleep_seconds=0,3600,0",
                   "--workers", "1", "--isolate", "--timeout", "5", "--out", str(out),
                   "--quiet", fmu_dir=fmu_dir)
    out_text, err = proc.communicate(timeout=300)
    assert time.monotonic() - started < 120  # not an hour: the hung child was killed
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert "3 runs (0 resumed), 1 failed or diverged" in out_text
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["status"]) == ["completed", "timeout", "completed"]
    assert "still running after 5 s" in table["error"][1]
    # the isolated runs give the rows an in-process sweep gives
    inside = tmp_path / "inside"
    proc = _twodof("sweep", str(path), "--vary", "sensor.sleep_seconds=0,0", "--workers",
                   "1", "--out", str(inside), "--quiet", fmu_dir=fmu_dir)
    assert proc.communicate(timeout=300)[0] and proc.returncode == 0
    same = pd.read_csv(inside / "sweep.csv")
    metrics = [c for c in same.columns if c not in ("run", "sensor.sleep_seconds", "status",
                                                    "error")]
    assert metrics
    # (dtypes differ where the timeout row's empty metrics made a column float)
    pd.testing.assert_frame_equal(table.loc[[0], metrics], same.loc[[0], metrics],
                                  check_exact=True, check_dtype=False)


def test_ctrl_c_stops_a_sweep_without_tracebacks(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    sweep = _twodof("sweep", str(_long_scenario(tmp_path, stop=60.0)), "--case", "pd",
                    "--vary", "controller.Kp=5:7:40", "--workers", "2", "--out", str(out),
                    "--quiet", fmu_dir=fmu_dir)
    log = out / "runs.jsonl"
    for _ in range(1200):  # until the first runs are logged
        if log.exists() and log.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    workers = _children(sweep.pid)
    sweep.send_signal(signal.SIGINT)
    started = time.monotonic()
    _, err = sweep.communicate(timeout=120)
    assert time.monotonic() - started < 30  # the workers were stopped, not waited for
    assert sweep.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "twodof: interrupted"
    rows, torn = read_jsonl(log)
    assert rows and not torn  # every logged row whole
    for _ in range(200):
        if not any(_alive(p) for p in workers):
            break
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers)


def test_a_full_disk_while_streaming_is_one_line(tmp_path: Path) -> None:
    import numpy as np

    from twodof.results.streaming import StreamedCase

    stream = StreamedCase("c", ["plant.y", "r"], ["plant.y", "r"], 10, tmp_path)
    stream.sink(np.arange(3.0), np.ones((3, 2)))

    class Full:
        def write(self, data: bytes) -> int:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def flush(self) -> None:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def close(self) -> None:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    for fh in stream._files:
        fh.close()
    stream._files = [Full() for _ in stream._files]  # type: ignore[misc]
    with pytest.raises(ResultWriteError, match=r"No space left on device"):
        stream.sink(np.arange(3.0, 6.0), np.ones((3, 2)))
    assert stream.count == 3  # the failed block is not counted
    with pytest.raises(ResultWriteError):
        stream.columns()
    stream.close()  # scratch files: closing a full disk's file is no error
    assert not any(p.exists() for p in stream.paths)
