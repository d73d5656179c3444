"""The "How to add a study" page, walked through as it stands: a toy study from a folder.

Tier 4: the page's two files (``<!-- file: NAME -->`` before each code block) are written
into a temporary folder, outside the package, and registered with ``$TWODOF_STUDY_PATH``
only. The toy study then runs through the command line as a user would: ``twodof list``
names it, ``run`` applies its design and analysis, ``report`` gives it a section with its
claim, ``claims --study toy`` checks its claim. The page states how many files a study
needs; the test counts them.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from twodof.studies.discovery import STUDY_PATH_VARIABLE

pytestmark = pytest.mark.fmu

PAGE = Path(__file__).resolve().parent.parent / "components" / "docs" / "add_study.md"
FILE_BLOCK = re.compile(r"<!-- file: (\S+) -->\n```\w*\n(.*?)```", re.DOTALL)


def _page_files() -> dict[str, str]:
    return dict(FILE_BLOCK.findall(PAGE.read_text(encoding="utf-8")))


@pytest.fixture
def toy(tmp_path: Path) -> Path:
    """Write the page's files under ``tmp_path``; return the study's folder."""
    for name, text in _page_files().items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")
    return tmp_path / "toy"


def _twodof(*args: object, study: Path, fmu_dir: Path, cwd: Path,
            status: int = 0) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, STUDY_PATH_VARIABLE: str(study), "TWODOF_FMU_DIR": str(fmu_dir)}
    proc = subprocess.run([sys.executable, "-m", "twodof", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == status, (args, proc.stdout, proc.stderr)
    return proc


def test_the_page_states_the_file_count_it_shows() -> None:
    files = _page_files()
    assert sorted(files) == ["toy/__init__.py", "toy/toy_step.toml"]
    count = re.search(r"\*\*Files a new study needs: (\d+)\*\*", PAGE.read_text())
    assert count and int(count.group(1)) == len(files)


def test_a_toy_study_from_a_folder_runs_through_run_report_and_claims(
        toy: Path, fmu_dir: Path, tmp_path: Path) -> None:
    listed = _twodof("list", study=toy, fmu_dir=fmu_dir, cwd=tmp_path).stdout
    assert "studies: arm, belt, qube, toy" in listed
    assert "toy_step" in listed  # its scenario, found in the study's folder

    _twodof("run", "toy_step", "--out", tmp_path / "run", "--quiet", study=toy,
            fmu_dir=fmu_dir, cwd=tmp_path)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    # the study's design set the gains (Kd = 0.041 Kp), and its analysis read them back
    assert metrics["designed.Kp_used"] == 7.5
    assert metrics["designed.Kd_used"] == pytest.approx(0.041 * 7.5, rel=1e-15)
    assert 0.0 < metrics["designed.settling_time"] < 0.2

    _twodof("report", "--scenario", "toy_step", "--out", tmp_path / "report", "--quiet",
            study=toy, fmu_dir=fmu_dir, cwd=tmp_path)
    report = (tmp_path / "report" / "report.html").read_text(encoding="utf-8")
    assert 'id="study-toy"' in report and "A toy study: the QUBE-Servo 2" in report
    assert 'id="claims-toy"' in report and "1 claims of the documentation" in report

    claims = _twodof("claims", "--study", "toy", "--quiet", study=toy, fmu_dir=fmu_dir,
                     cwd=tmp_path).stdout.splitlines()
    assert claims[0].split() == ["toy.settles", "beyond", "the", "paper", "holds"]
    assert claims[-1] == "1 of 1 claims hold"


def test_a_folder_without_a_study_is_named_in_one_line(tmp_path: Path, fmu_dir: Path) -> None:
    (tmp_path / "empty").mkdir()
    proc = _twodof("claims", "--study", "empty", study=tmp_path / "empty", fmu_dir=fmu_dir,
                   cwd=tmp_path, status=2)
    (line,) = proc.stderr.strip().splitlines()
    assert str(tmp_path / "empty") in line and "no __init__.py" in line
