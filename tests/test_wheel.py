"""The wheel as a user gets it: its files, then every command of an install with no compiler.

Every command runs from an empty directory with a fresh HOME.

The wheel is built once per session from this tree. Its prebuilt FMUs are the session's
own (``$TWODOF_WHEEL_REUSE``, copied only when their build record matches today's sources,
as at run time), so the test does not compile them a second time; the build backend's
compiling path is the one README command 1 and every release take.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

from conftest import once
from twodof.cosim.kernel import KERNEL_TARGETS, kernel_name
from twodof.fmu.builder import BACKENDS, BUILTIN_FMUS, fmu_file

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "components" / "twodof"

pytestmark = pytest.mark.fmu

_BIN = "Scripts" if os.name == "nt" else "bin"


def _run(*args: str | Path, cwd: Path, env: dict[str, str] | None = None,
         status: int | None = 0) -> subprocess.CompletedProcess:
    """Run a command; check its exit status (None: any)."""
    proc = subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, check=False, timeout=900)
    assert status is None or proc.returncode == status, \
        f"{args}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.fixture(scope="module")
def wheel(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build the wheel of this tree, its prebuilt FMUs taken from the session's build."""
    def build(base: Path) -> None:
        env = {**os.environ, "TWODOF_WHEEL_REUSE": str(fmu_dir)}
        # no build isolation: the toolchain the backend asks for is this environment's (the
        # test extra holds it), so no second copy of zig is installed for the test
        _run(sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
             "--no-build-isolation", "-w", base / "dist", ROOT, cwd=base, env=env)

    (found,) = (once(tmp_path_factory, "wheel", build) / "dist").glob("twodof-*.whl")
    return found


def _source_files() -> set[str]:
    """Name what the wheel must hold of the source tree, by its path inside the wheel."""
    names = {f"twodof/{p.relative_to(PACKAGE).as_posix()}"
             for p in PACKAGE.rglob("*")
             if p.is_file() and "__pycache__" not in p.parts
             and p.suffix in (".py", ".c", ".h", ".typed")}
    names |= {f"twodof/scenarios/{p.name}" for p in (ROOT / "scenarios").glob("*.toml")}
    return names


def _prebuilt_files() -> set[str]:
    names = {f"twodof/prebuilt/{fmu_file(n, Path(), b, fmi).as_posix()}"
             for n in BUILTIN_FMUS for b in BACKENDS for fmi in (2, 3)}
    names |= {f"twodof/prebuilt/kernel/{t}/{kernel_name(suffix)}"
              for t, suffix in KERNEL_TARGETS.items()}
    return names


def test_an_isolated_build_installs_everything_building_the_fmus_imports() -> None:
    """An isolated build env holds only what the backend asks for: every import it needs.

    (The tests build the wheel without isolation, so a missing requirement would show only on
    a user's ``pip install .``: pythonfmu3 once was.)
    """
    import ast

    from twodof.build_backend import _requirement_name, toolchain_requirements

    sources = [*(PACKAGE / "fmu").rglob("*.py"), *(PACKAGE / "models").glob("*.py"),
               PACKAGE / "build_backend.py", PACKAGE / "cosim" / "kernel.py"]
    imported = set()
    for path in sources:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                imported.add(node.module.split(".")[0])
    third_party = imported - set(sys.stdlib_module_names) - {"twodof", "setuptools"}
    asked = {_requirement_name(r) for r in toolchain_requirements(ROOT / "pyproject.toml")}
    assert third_party <= asked, f"the build backend does not ask for {third_party - asked}"


def test_the_wheel_holds_the_source_tree_and_every_prebuilt_fmu(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = {n for n in zf.namelist() if not n.endswith("/")}
        record = next(n for n in names if n.endswith(".dist-info/RECORD"))
        recorded = {line.split(",")[0] for line in zf.read(record).decode().splitlines()}
    packaged = {n for n in names if ".dist-info/" not in n}
    # every subpackage, module, C file and scenario; nothing the tree does not hold
    assert _source_files() - packaged == set(), "missing from the wheel"
    assert packaged - _source_files() - _prebuilt_files() == set(), "not in the source tree"
    assert _prebuilt_files() <= packaged
    assert names <= recorded  # RECORD lists what the backend added, with hashes


def test_the_prebuilt_native_fmus_carry_three_platforms(wheel: Path, tmp_path: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        data = zf.read("twodof/prebuilt/native/QubeServo2.fmu")
    (tmp_path / "q.fmu").write_bytes(data)
    with zipfile.ZipFile(tmp_path / "q.fmu") as fmu:
        binaries = {n for n in fmu.namelist() if n.startswith("binaries/")}
        record = json.loads(fmu.read("resources/twodof_fmu.json"))
    assert binaries == {"binaries/linux64/QubeServo2.so", "binaries/win64/QubeServo2.dll",
                        "binaries/darwin64/QubeServo2.dylib"}
    assert set(record["targets"]) == {"linux64", "win64", "darwin64"}
    with zipfile.ZipFile(wheel) as zf:  # the FMI 3.0 twin: FMI 3.0's platform folders
        (tmp_path / "q3.fmu").write_bytes(zf.read("twodof/prebuilt/fmi3/native/QubeServo2.fmu"))
    with zipfile.ZipFile(tmp_path / "q3.fmu") as fmu:
        binaries = {n for n in fmu.namelist() if n.startswith("binaries/")}
    assert binaries == {"binaries/x86_64-linux/QubeServo2.so",
                        "binaries/x86_64-windows/QubeServo2.dll",
                        "binaries/x86_64-darwin/QubeServo2.dylib"}


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Install the wheel in a fresh venv (no system packages, so no compiler)."""
    def install(base: Path) -> None:
        venv.create(base / "venv", with_pip=True)
        # without PYTHONPATH: a source tree on it would make pip skip twodof as installed
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        _run(base / "venv" / _BIN / "python", "-m", "pip", "install", "--quiet", wheel,
             cwd=base, env=env)

    return once(tmp_path_factory, "venv", install) / "venv" / _BIN


@pytest.fixture
def user(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """Give an empty working directory and the environment of a new user (fresh HOME)."""
    work = tmp_path / "empty"
    work.mkdir()
    home = tmp_path / "home"
    home.mkdir()
    dropped = ("PYTHONPATH", "VIRTUAL_ENV", "TWODOF_FMU_DIR", "XDG_CACHE_HOME",
               "TWODOF_WHEEL_REUSE")
    env = {k: v for k, v in os.environ.items() if k not in dropped}
    env["HOME"] = str(home)
    return work, env


def _metrics(directory: Path) -> dict:
    return json.loads((directory / "metrics.json").read_text())


def test_the_installed_wheel_has_no_compiler_and_runs_at_once(
        installed: Path, user: tuple[Path, dict[str, str]]) -> None:
    work, env = user
    home = Path(env["HOME"])
    where = _run(installed / "python", "-c", "import twodof, importlib.util as u; "
                 "print(twodof.__file__, u.find_spec('ziglang'))", cwd=work, env=env).stdout
    assert str(ROOT) not in where and where.split()[1] == "None"
    help_text = _run(installed / "twodof", "--help", cwd=work, env=env).stdout
    for command in ("build", "run", "report", "claims", "check", "sweep", "export-ssp",
                    "import-ssp", "info", "identify", "design", "fetch", "list"):
        assert f"    {command}" in help_text
    assert "``" not in help_text
    listing = _run(installed / "twodof", "list", cwd=work, env=env).stdout
    for scenario in (ROOT / "scenarios").glob("*.toml"):
        assert scenario.stem in listing
    proc = _run(installed / "twodof", "run", "qube_pd_step", cwd=work, env=env)
    assert "building" not in proc.stderr  # the wheel's FMUs, nothing compiled
    out = work / "runs" / "qube_pd_step"
    metrics = _metrics(out)
    assert metrics["pd.status"] == metrics["pd_retuned.status"] == "completed"
    assert (out / "qube_pd_step.png").read_bytes().startswith(b"\x89PNG")
    # the wheel's compiled tick loop: same bytes, and nothing built into the cache
    _run(installed / "twodof", "run", "qube_pd_step", "--engine", "compiled", "--out",
         work / "compiled", "--quiet", cwd=work, env=env)
    assert (work / "compiled" / "timeseries.csv").read_bytes() == \
        (out / "timeseries.csv").read_bytes()
    # the wheel's FMI 3.0 FMUs: the same bytes again, nothing built either
    fmi3 = _run(installed / "twodof", "run", "qube_pd_step", "--fmi", "3", "--out",
                work / "fmi3", "--quiet", cwd=work, env=env)
    assert "building" not in fmi3.stderr
    assert (work / "fmi3" / "timeseries.csv").read_bytes() == \
        (out / "timeseries.csv").read_bytes()
    assert not list((home / ".cache").glob("twodof/*/fmus/**/*.fmu"))
    assert not list((home / ".cache").glob("twodof/*/kernel/*"))
    # a parameter set on the command line changes the run, and is checked like the file's
    _run(installed / "twodof", "run", "qube_pd_step", "--case", "pd", "--set",
         "controller.Kp=3.0", "--out", work / "kp3", "--quiet", cwd=work, env=env)
    assert _metrics(work / "kp3")["pd.settling_time"] != metrics["pd.settling_time"]
    bad = _run(installed / "twodof", "run", "qube_pd_step", "--set", "controler.Kp=3",
               cwd=work, env=env, status=2)
    assert bad.stderr.count("\n") == 1 and "did you mean 'controller'" in bad.stderr


def test_every_command_runs_from_the_wheel(installed: Path,
                                           user: tuple[Path, dict[str, str]]) -> None:
    work, env = user
    twodof = installed / "twodof"
    info = _run(twodof, "info", "QubeServo2", cwd=work, env=env).stdout
    assert "linux64" in info and "win64" in info and "darwin64" in info
    checked = _run(twodof, "check", "arm_fig5", cwd=work, env=env).stdout
    assert "arm_fig5.nominal_synthesized: ok" in checked
    _run(twodof, "sweep", "qube_fig5", "--case", "cnf_nominal", "--vary",
         "plant.m_d=0.03,0.05", "--workers", "1", "--quiet", "--out", work / "sweep",
         cwd=work, env=env)
    assert len((work / "sweep" / "sweep.csv").read_text().splitlines()) == 3
    _run(twodof, "export-ssp", "qube_pd_step", "--case", "pd", "-o", work / "loop.ssp",
         cwd=work, env=env)
    _run(twodof, "import-ssp", work / "loop.ssp", "-o", work / "loop.toml", cwd=work, env=env)
    _run(twodof, "run", work / "loop.toml", "--out", work / "ssp_run", "--quiet", cwd=work,
         env=env)
    claims = _run(twodof, "claims", "--study", "qube", "--quiet", cwd=work, env=env).stdout
    assert claims.splitlines()[-1].endswith("claims hold")
    _run(twodof, "report", "--scenario", "qube_pd_step", "--out", work / "report", "--quiet",
         cwd=work, env=env)
    assert "qube_pd_step" in (work / "report" / "report.html").read_text()
    designed = _run(twodof, "design", "QubeServo2", "--input", "v_m", "--output", "theta",
                    "--settling", "0.3", "--reference", "1", "--rate", "500", "--out",
                    work / "design", cwd=work, env=env, status=None)
    assert designed.returncode in (0, 1), designed.stderr  # 1: a spec missed, said so
    assert "pythonfmu controller FMU" in designed.stderr  # no compiler: said which
    assert list((work / "design").glob("*.fmu"))
    built = _run(twodof, "build", "--dest", work / "fmus", cwd=work, env=env)
    assert built.stdout.count("copied") == 2 * len(BUILTIN_FMUS)  # none compiled
    refused = _run(twodof, "build", "--dest", work / "fmus", "--force", cwd=work, env=env,
                   status=1)
    assert "pip install 'twodof[build]'" in refused.stderr
    assert refused.stderr.count("twodof: error:") == 1
