"""Every command's bad input: one line, the right exit code, never a traceback.

The cases are data (``tests/corpus/commands.toml``: the command line, the exit code and
the line expected); this file makes the placeholders they name and runs each through
:func:`twodof.app.cli.main` in this process. An exception escaping ``main`` (what a user would
see as a traceback) fails the case. The scenario-file corpus runs through ``run``,
``check``, ``export-ssp`` and ``sweep`` in ``tests/test_reliability.py``;
``tests/corpus/count.py`` prints how many cases each command has in both.
"""

from __future__ import annotations

import re
import sys
import tomllib
import zipfile
from pathlib import Path
from typing import Any

import pytest

from faulty_loop import faulty_scenario_file

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(__file__).parent / "corpus" / "commands.toml"
CASES: list[dict[str, Any]] = tomllib.loads(CORPUS.read_text())["case"]
#: every command of the command line, each of which must have cases here
COMMANDS = ("build", "export", "run", "check", "sweep", "export-ssp", "import-ssp", "info",
            "identify", "design", "list", "report", "claims")

pytestmark = pytest.mark.fmu


def test_the_command_corpus_is_well_formed_and_covers_every_command() -> None:
    names = [c["name"] for c in CASES]
    assert len(names) == len(set(names)), "case names must be unique"
    for case in CASES:
        assert set(case) <= {"name", "args", "exit", "message", "stdout", "env", "linux",
                             "usage"}, case["name"]
        assert case["exit"] in (0, 1, 2), case["name"]
        assert ("message" in case) == (case["exit"] != 0), case["name"]
        assert case["args"][0] in COMMANDS, case["name"]
    counts = {c: sum(case["args"][0] == c for case in CASES) for c in COMMANDS}
    assert all(n >= 3 for n in counts.values()), counts


@pytest.fixture(scope="module")
def places(fmu_dir: Path, bad_dir: Path, tmp_path_factory: pytest.TempPathFactory
           ) -> dict[str, str]:
    """Make the files and directories the placeholders name (shared, never written to)."""
    base = tmp_path_factory.mktemp("command_corpus")
    (base / "file.txt").write_text("a regular file\n")
    (base / "loop_a").symlink_to(base / "loop_b")
    (base / "loop_b").symlink_to(base / "loop_a")
    (base / "dangling.toml").symlink_to(base / "nothing_here")
    (base / "binary.toml").write_bytes(b"\xfd\xfe\x00\x01")
    listing = base / "listing"
    listing.mkdir()
    (listing / "good.toml").write_text('title = "A good one"\n[simulation]\nstep = 0.01\n')
    (listing / "bad.toml").write_text("[[cases\n")
    (listing / "binary.toml").write_bytes(b"\xfd\xfe")
    (listing / "folder.toml").mkdir()
    (listing / "loop.toml").symlink_to(base / "loop_a")
    foreign = base / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not twodof's\n")
    (foreign / "x.ssp").mkdir()
    damaged = base / "damaged"
    damaged.mkdir()
    (damaged / "runs.jsonl").write_text('{\n{"run": 0}\n')
    (base / "garbage.ssp").write_bytes(b"not a zip archive\n")
    with zipfile.ZipFile(base / "empty.ssp", "w") as archive:
        archive.writestr("resources/readme.txt", "no SystemStructure.ssd here")
    faulty = base / "faulty"
    faulty.mkdir()
    return {
        "FMUS": str(fmu_dir), "BAD": str(bad_dir), "FILE": str(base / "file.txt"),
        "LOOP": str(base / "loop_a"), "DANGLING": str(base / "dangling.toml"),
        "NOT_UTF8": str(base / "binary.toml"), "LISTDIR": str(listing),
        "FOREIGN": str(foreign), "DAMAGED": str(damaged),
        "SCENARIO": str(ROOT / "scenarios" / "qube_pd_step.toml"),
        "FAULTY": str(faulty_scenario_file(faulty, fmu_dir, "fail_at_step = 4",
                                           metrics=True)),
        "UNWRITABLE": "/sys/twodof", "NOT_SSP": str(base / "garbage.ssp"),
        "NO_SSD": str(base / "empty.ssp"),
    }


def _fill(text: str, places: dict[str, str]) -> str:
    return re.sub(r"\{([A-Z_0-9]+)\}", lambda m: places[m[1]], text)


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_command_case(case: dict[str, Any], places: dict[str, str], tmp_path: Path,
                      capsys: pytest.CaptureFixture[str],
                      monkeypatch: pytest.MonkeyPatch) -> None:
    from twodof.app.cli import main

    if case.get("linux") and not sys.platform.startswith("linux"):
        pytest.skip("needs Linux (/sys refuses new directories)")
    monkeypatch.setenv("TWODOF_FMU_DIR", places["FMUS"])
    monkeypatch.chdir(tmp_path)  # default output directories (runs/...) land here
    for key, value in case.get("env", {}).items():
        monkeypatch.setenv(key, value)
    args = [_fill(a, {**places, "TMP": str(tmp_path)}) for a in case["args"]]
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == case["exit"], err
    lines = err.strip().splitlines()
    if case.get("usage"):
        assert lines[0].startswith("usage: twodof"), err
        assert re.search(case["message"], lines[-1]), lines[-1]
        return
    errors = [line for line in lines if line.startswith("twodof: error: ")]
    # besides the error: only twodof's own one-line notes (warnings, building ...)
    assert all(line.startswith("twodof: ") for line in lines), err
    if case["exit"] == 0:
        assert not errors, err
        assert re.search(case["stdout"], out), out
        return
    assert len(errors) == 1, err
    assert re.search(case["message"], errors[0].removeprefix("twodof: error: ")), errors[0]
