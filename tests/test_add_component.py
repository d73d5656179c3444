"""How to add a component (components/docs/add_component.md), walked through as a user would.

The page's files are its code blocks captioned with a path: they are written into a
temporary folder, never into the package, so the page and this test cannot drift. The
component folder is registered through ``$TWODOF_COMPONENT_PATH`` (and, once, by an entry
point), both FMUs are built by ``twodof build``, they agree step by step under fmpy, the
pythonfmu one runs with nothing of the folder or of twodof, a scenario of the page runs
through the command line on both backends, and each broken registration is one line.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import once
from native_harness import Slave
from twodof.fmu.builder import BUILTIN_FMUS
from twodof.fmu.component_model import bundled_source, model_class, model_module
from twodof.fmu.registry import Component, ComponentError

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "components" / "docs" / "add_component.md"
FOLDER = "first_order_lag"  # the component folder of the page
NAME = "FirstOrderLag"

_BLOCK = re.compile(r"^```\{code-block\} \w+\n:caption: (\S+)\n\n(.*?)^```$",
                    re.MULTILINE | re.DOTALL)


def page_files() -> dict[str, str]:
    """Return the page's files: caption (a path) → text of its code block."""
    files = dict(_BLOCK.findall(PAGE.read_text(encoding="utf-8")))
    assert files, f"no captioned code blocks on {PAGE.name}"
    return files


def _twodof(*args: str, cwd: Path, path: str | None = None,
            pythonpath: str | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m twodof`` as a user would, with ``$TWODOF_COMPONENT_PATH`` = ``path``."""
    env = {k: v for k, v in os.environ.items() if k != "TWODOF_COMPONENT_PATH"}
    if path is not None:
        env["TWODOF_COMPONENT_PATH"] = path
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [env.get("PYTHONPATH"), pythonpath]))
    return subprocess.run([sys.executable, "-m", "twodof", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, check=False, timeout=600)


def _write_page(directory: Path) -> None:
    for caption, text in page_files().items():
        target = directory / caption
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")


@pytest.fixture(scope="module")
def user(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    """Give the user's directory: the page's files, and an FMU directory ``twodof build`` filled.

    The FMU directory starts with copies of the session's built-in FMUs (kept by the build,
    current), so the build compiles the registered component alone; its output is kept in
    ``build.out`` for the test of what it said.
    """
    def make(directory: Path) -> None:
        _write_page(directory)
        fmus = directory / "fmus"
        for path in [*fmu_dir.glob("*.fmu"), *fmu_dir.glob("native/*.fmu")]:
            target = fmus / path.relative_to(fmu_dir)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
        built = _twodof("build", "--dest", str(fmus), cwd=directory,
                        path=str(directory / FOLDER))
        assert built.returncode == 0, built.stderr
        (directory / "build.out").write_text(built.stdout)

    return once(tmp_path_factory, "add_component", make)


def test_a_new_plant_is_three_files_and_the_page_says_so() -> None:
    files = page_files()
    written = sorted(Path(c).name for c in files if Path(c).parent.name == FOLDER)
    assert written == ["component.toml", "first_order_lag.c", "first_order_lag.py"]
    assert "A new plant is **three files**" in PAGE.read_text(encoding="utf-8")
    # beside them the user writes a scenario to use it: not part of the component
    assert sorted(c for c in files if Path(c).parent.name != FOLDER) == ["lag_pd_step.toml"]


def test_the_model_file_knows_nothing_of_fmi() -> None:
    text = page_files()[f"{FOLDER}/{FOLDER}.py"]
    imports = re.findall(r"^(?:from|import) (\S+)", text, re.MULTILINE)
    assert imports == ["__future__", "collections.abc", "numpy", "twodof.models.interface",
                       "twodof.models.linear"]
    assert not re.search(r"fmi|pythonfmu|twodof\.fmu|slave", text, re.IGNORECASE)


def test_twodof_build_builds_both_backends_of_the_registered_component_only(
        user: Path) -> None:
    lines = (user / "build.out").read_text().splitlines()
    built = [line.split()[0] for line in lines if line.endswith(", built)")]
    assert sorted(built) == sorted([str(user / "fmus" / f"{NAME}.fmu"),
                                    str(user / "fmus" / "native" / f"{NAME}.fmu")])
    everyone = 2 * (len(BUILTIN_FMUS) + 1)  # the built-in components and this one, 2 backends
    assert len(lines) == everyone
    # unchanged files: current by the source hash, kept
    again = _twodof("build", "--dest", str(user / "fmus"), cwd=user, path=str(user / FOLDER))
    assert again.returncode == 0, again.stderr
    assert again.stdout.count(", kept)") == everyone


def test_twodof_info_describes_it_by_name(user: Path) -> None:
    proc = _twodof("info", NAME, "--fmus", str(user / "fmus"), cwd=user,
                   path=str(user / FOLDER))
    assert proc.returncode == 0, proc.stderr
    assert f"file          {user / 'fmus' / 'native' / NAME}.fmu" in proc.stdout
    for row in (r"K\s+parameter\s+Real\s+rad/V\s+2\.0", r"u\s+input\s+Real\s+V",
                r"u_applied\s+output", r"y_exact\s+local\s+Real\s+rad"):
        assert re.search(row, proc.stdout), row


def _trace(path: Path, tmp: Path, name: str, script: list[tuple[float, float]],
           **parameters: float) -> np.ndarray:
    slave = Slave(path, tmp, name, **parameters)
    signals = ("y", "y_exact", "u_applied")
    rows, t = [slave.get(*signals)], 0.0
    for u, h in script:
        slave.set(u=u)
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.get(*signals))
    slave.close()
    return np.array(rows)


@pytest.mark.parametrize("parameters", [{}, {"u_min": -1.0, "u_max": 3.0, "resolution": 0.0},
                                        {"K": -0.5, "T": 1e-3, "resolution": 0.01}],
                         ids=["defaults", "narrow_exact", "fast_coarse"])
def test_the_two_fmus_agree_step_by_step(user: Path, tmp_path: Path,
                                         parameters: dict[str, float]) -> None:
    rng = np.random.default_rng(len(parameters))
    steps = (0.002, 0.001, 0.0005, 0.004)
    script = [(float(rng.normal(0.0, 8.0)), float(steps[int(rng.integers(len(steps)))]))
              for _ in range(400)]
    python = _trace(user / "fmus" / f"{NAME}.fmu", tmp_path, "py", script, **parameters)
    native = _trace(user / "fmus" / "native" / f"{NAME}.fmu", tmp_path, "c", script,
                    **parameters)
    assert np.array_equal(python, native)  # to the bit, as the built-in components
    lo, hi = parameters.get("u_min", -10.0), parameters.get("u_max", 10.0)
    assert np.array_equal(python[1:, 2], np.clip([u for u, _ in script], lo, hi))
    step = parameters.get("resolution", 0.001)
    if step:
        assert np.all(np.abs(python[:, 0] - python[:, 1]) <= step / 2 + 1e-12)
        assert np.allclose(python[:, 0] / step, np.round(python[:, 0] / step), atol=1e-9)
    else:
        assert np.array_equal(python[:, 0], python[:, 1])


def test_many_instances_of_the_pythonfmu_fmu_run_in_one_process(user: Path,
                                                                 tmp_path: Path) -> None:
    # pythonfmu runs the generated script again for each instance (builder._generated_script)
    script = [(7.0, 0.002)] * 5
    traces = [_trace(user / "fmus" / f"{NAME}.fmu", tmp_path, f"inst{i}", script, u_max=5.0)
              for i in range(6)]
    assert all(np.array_equal(trace, traces[0]) for trace in traces)
    assert traces[0][-1, 2] == 5.0


def test_the_lag_follows_its_closed_form(user: Path, tmp_path: Path) -> None:
    # u = 7 V held for 0.1 s, clipped to 5 V: y = K u_applied (1 - exp(-t / T))
    script = [(7.0, 0.002)] * 50
    trace = _trace(user / "fmus" / "native" / f"{NAME}.fmu", tmp_path, "closed", script,
                   u_max=5.0)
    t = 0.002 * np.arange(51)
    assert np.allclose(trace[:, 1], 2.0 * 5.0 * (1.0 - np.exp(-t / 0.05)), rtol=1e-12,
                       atol=1e-14)


def test_the_pythonfmu_fmu_runs_without_the_folder_and_without_twodof(
        user: Path, tmp_path: Path) -> None:
    fmu = tmp_path / f"{NAME}.fmu"  # a copy elsewhere: nothing points back at the folder
    shutil.copyfile(user / "fmus" / f"{NAME}.fmu", fmu)
    with zipfile.ZipFile(fmu) as zf:
        bundled = [n for n in zf.namelist() if n.endswith(f"/registered/{FOLDER}.py")]
        assert len(bundled) == 1 and re.fullmatch(r"resources/twodof_rt_\w+/registered/"
                                                  rf"{FOLDER}\.py", bundled[0])
        carried = zf.read(bundled[0]).decode()
    package = bundled[0].split("/")[1]
    original = (user / FOLDER / f"{FOLDER}.py").read_text()
    assert carried == original.replace("from twodof.models.", f"from {package}.models.")
    script = textwrap.dedent(f"""
        import sys
        from fmpy import simulate_fmu
        result = simulate_fmu({str(fmu)!r}, stop_time=0.1, step_size=0.002,
                              output_interval=0.002, start_values={{"u": 3.0}},
                              output=["y_exact"])
        model = sys.modules["{package}.registered.{FOLDER}"].__file__
        print(result["y_exact"][-1], "twodof" in sys.modules, model)
    """)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "TWODOF_COMPONENT_PATH")}
    out = subprocess.run([sys.executable, "-I", "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, env=env, check=False)
    assert out.returncode == 0, out.stderr
    value, imported, model = out.stdout.split()[-3:]
    assert float(value) == pytest.approx(2.0 * 3.0 * (1.0 - math.exp(-0.1 / 0.05)),
                                         rel=1e-12)
    assert imported == "False"  # twodof itself was never imported
    assert str(user) not in model  # the model file came from the FMU's resources


def test_the_native_fmu_compiles_the_users_c_file(user: Path) -> None:
    with zipfile.ZipFile(user / "fmus" / "native" / f"{NAME}.fmu") as zf:
        names = set(zf.namelist())
        own = zf.read(f"sources/{FOLDER}.c")
        header = zf.read(f"sources/{FOLDER}_interface.h").decode()
        description = zf.read("modelDescription.xml").decode()
    assert own == (user / FOLDER / f"{FOLDER}.c").read_bytes()
    assert {"sources/numerics.c", "sources/twodof_fmi2.c"} <= names  # the shared layer
    assert f"binaries/linux64/{NAME}.so" in names
    assert "#define VR_y " in header and "#define IN_u 0" in header
    assert "<SourceFiles>" in description and f'name="{FOLDER}.c"' in description


def _run(user: Path, out: str, *extra: str) -> pd.DataFrame:
    proc = _twodof("run", "lag_pd_step.toml", "--fmus", str(user / "fmus"), "--out", out,
                   "--quiet", *extra, cwd=user, path=str(user / FOLDER))
    assert proc.returncode == 0, proc.stderr
    return pd.read_csv(user / out / "timeseries.csv")


def test_the_pages_scenario_runs_from_the_command_line_on_both_backends(user: Path) -> None:
    native = _run(user, "runs/lag")
    python = _run(user, "runs/lag_python", "--backend", "python")
    pd.testing.assert_frame_equal(native, python, check_exact=True)
    assert native["controller.u"].max() == 10.0  # Kp = 10 asks for 10 V at the step,
    assert native["plant.u_applied"].max() == 5.0  # the lag gets its limit
    settled = native[native["time"] >= 0.3]["plant.y"]
    assert np.all(np.abs(settled - 20.0 / 21.0) <= 0.001)  # K Kp / (1 + K Kp), quantized
    assert np.allclose(native["plant.y"] / 0.001, np.round(native["plant.y"] / 0.001))


def test_an_entry_point_registers_the_same_component(user: Path, tmp_path: Path) -> None:
    # an installed package: its dist-info names the folder, a package of its own
    site = tmp_path / "site"
    shutil.copytree(user / FOLDER, site / "lagpkg" / FOLDER)
    (site / "lagpkg" / "__init__.py").write_text("")
    info = site / "lagpkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: lagpkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        f"[twodof.components]\n{NAME} = lagpkg.{FOLDER}\n")
    proc = _twodof("build", "--dest", str(tmp_path / "fmus"), "--backend", "python",
                   cwd=tmp_path, pythonpath=str(site))
    assert proc.returncode == 0, proc.stderr
    # the same bytes as the build from the other folder: nothing of the folder is in it
    assert (tmp_path / "fmus" / f"{NAME}.fmu").read_bytes() == \
        (user / "fmus" / f"{NAME}.fmu").read_bytes()
    twice = _twodof("build", "--dest", str(tmp_path / "fmus"), "--backend", "python",
                    cwd=tmp_path, path=str(user / FOLDER), pythonpath=str(site))
    assert twice.returncode == 2
    assert twice.stderr.strip().endswith("(rename one, or register it once)")


def _breaks(folder: Path, old: str, new: str, file: str) -> None:
    path = folder / file
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


BREAKAGES: dict[str, tuple[Callable[[Path], None], str]] = {
    "no registration": (lambda f: (f / "component.toml").unlink(),
                        r"\$TWODOF_COMPONENT_PATH folder {folder}: has no component\.toml "
                        r"\(write one there: "),
    "model file missing": (lambda f: (f / f"{FOLDER}.py").unlink(),
                           r"{folder}/component\.toml: model = 'first_order_lag\.py': no such "
                           r"file in {folder} \(write the model class"),
    "C file missing": (lambda f: (f / f"{FOLDER}.c").unlink(),
                       r"{folder}/component\.toml: native = 'first_order_lag\.c': no such "
                       r"file in {folder} \(write the model equations in C there"),
    "built-in name": (lambda f: _breaks(f, f'"{NAME}"', '"QubeServo2"', "component.toml"),
                      r"{folder}/component\.toml: name = 'QubeServo2' is a built-in "
                      r"component of twodof: give yours another name"),
    "INTERFACE name": (lambda f: _breaks(f, f'name="{NAME}"', 'name="Lag"', f"{FOLDER}.py"),
                       r"{folder}/first_order_lag\.py: INTERFACE is named 'Lag', its "
                       r"component\.toml 'FirstOrderLag': give both the one model identifier"),
    "convention": (lambda f: _breaks(f, "def get_state", "def state", f"{FOLDER}.py"),
                   r"{folder}/first_order_lag\.py: class FirstOrderLag has no get_state "),
    "import": (lambda f: _breaks(f, "import numpy as np\n", "import numpy as np\nimport scipy\n",
                                 f"{FOLDER}.py"),
               r"{folder}/first_order_lag\.py: line \d+: imports scipy; an FMU runs with "
               r"Python and numpy only"),
    "unknown key": (lambda f: _breaks(f, "native =", "natve =", "component.toml"),
                    r"{folder}/component\.toml: unknown key 'natve' .*did you mean 'native'\?"),
}


@pytest.mark.parametrize("breakage", list(BREAKAGES))
def test_a_broken_registration_is_one_line_naming_the_file_and_the_fix(
        user: Path, tmp_path: Path, breakage: str) -> None:
    folder = tmp_path / FOLDER
    shutil.copytree(user / FOLDER, folder)
    breaks, message = BREAKAGES[breakage]
    breaks(folder)
    proc = _twodof("build", "--dest", str(tmp_path / "fmus"), "--backend", "python",
                   cwd=tmp_path, path=str(folder))
    assert proc.returncode == 2  # bad input
    assert proc.stdout == "" and not list(tmp_path.rglob("*.fmu"))  # nothing built
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert re.match("twodof: error: " + message.format(folder=re.escape(str(folder))),
                    lines[0]), lines[0]


def test_a_broken_registration_stops_only_what_names_it(user: Path, tmp_path: Path) -> None:
    folder = tmp_path / FOLDER
    shutil.copytree(user / FOLDER, folder)
    (folder / f"{FOLDER}.c").unlink()
    scenario = (user / "lag_pd_step.toml").read_text()
    (tmp_path / "lag_pd_step.toml").write_text(scenario)
    proc = _twodof("check", "lag_pd_step.toml", "--fmus", str(user / "fmus"), cwd=tmp_path,
                   path=str(folder))
    assert proc.returncode == 2
    assert proc.stderr.startswith("twodof: error: lag_pd_step.toml: fmus.plant.fmu = "
                                  f"'{NAME}': {folder}/component.toml: native = ")
    # a scenario of built-in FMUs alone reads no registration
    ok = _twodof("check", "qube_pd_step", "--fmus", str(user / "fmus"), cwd=tmp_path,
                 path=str(folder))
    assert ok.returncode == 0, ok.stderr


def _registered(tmp_path: Path, model: str) -> Component:
    """Register a component whose model file is ``model`` (the page's C file beside it)."""
    files = page_files()
    folder = tmp_path / "component"
    folder.mkdir()
    (folder / "lag.py").write_text(model)
    (folder / "lag.c").write_text(files[f"{FOLDER}/{FOLDER}.c"])
    return Component(NAME, folder / "lag.py", folder / "lag.c", None, f"folder {folder}")


def test_the_bundled_model_file_imports_the_fmus_copy_of_twodof(tmp_path: Path) -> None:
    text = page_files()[f"{FOLDER}/{FOLDER}.py"].replace(
        "from twodof.models.linear import ZOHStepper\n",
        "from twodof.models.linear import ZOHStepper; from twodof.models import saturation\n"
        "\n\ndef _late() -> object:\n    from twodof.models.saturation import saturate\n"
        "    return saturate\n")
    item = _registered(tmp_path, text)
    assert model_class(item).__name__ == NAME  # imported in-process, as it is written
    bundled = bundled_source(item, "twodof_rt_0123456789")
    assert "from twodof." not in bundled
    assert ("from twodof_rt_0123456789.models.linear import ZOHStepper; "
            "from twodof_rt_0123456789.models import saturation\n") in bundled
    assert "    from twodof_rt_0123456789.models.saturation import saturate\n" in bundled


@pytest.mark.parametrize(("line", "reason"), [
    ("import twodof.models.linear\n", "imports twodof.models.linear; a model file imports of "
                                      "twodof only twodof.models, as from twodof.models.X"),
    ("from twodof.fmu.slave import TwodofSlave\n", "imports twodof.fmu.slave; "),
    ("from . import helpers\n", "a relative import; "),
    ("import pandas\n", "imports pandas; an FMU runs with Python and numpy only"),
])
def test_a_model_file_imports_only_what_an_fmu_carries(tmp_path: Path, line: str,
                                                       reason: str) -> None:
    text = page_files()[f"{FOLDER}/{FOLDER}.py"].replace("import numpy as np\n",
                                                        f"import numpy as np\n{line}")
    item = _registered(tmp_path, text)
    with pytest.raises(ComponentError, match=rf"^{re.escape(str(item.model))}: line 8: "
                                             rf"{re.escape(reason)}"):
        model_module(item)


def test_a_model_file_alone_builds_both_fmus_checked_equal_and_runs(tmp_path: Path,
                                                                   fmu_dir: Path) -> None:
    """Section 6 of the page, verbatim, in a fresh directory: no component.toml at all."""
    text = PAGE.read_text(encoding="utf-8")
    section = text[text.index("## 6. Or: a model file alone"):text.index("## When something")]
    build_line, run_line = re.findall(r"^(?:\S+=\S+ )?python3 -m twodof .*$", section,
                                      re.MULTILINE)
    _write_page(tmp_path)
    (tmp_path / FOLDER / "component.toml").unlink()
    fmus = tmp_path / "fmus"
    for path in [*fmu_dir.glob("*.fmu"), *fmu_dir.glob("native/*.fmu")]:  # the built-in ones
        target = fmus / path.relative_to(fmu_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    built = _twodof(*build_line.split()[3:], cwd=tmp_path)
    assert built.returncode == 0, built.stderr
    said = built.stdout.splitlines()
    assert said[-1] == re.search(r"^FirstOrderLag: .*$", section, re.MULTILINE).group(0)
    assert sorted(tmp_path / line.split()[0] for line in said[:-1]) == [
        fmus / f"{NAME}.fmu", fmus / "native" / f"{NAME}.fmu"]  # that one alone
    with zipfile.ZipFile(fmus / "native" / f"{NAME}.fmu") as archive:
        assert {n.split("/")[1] for n in archive.namelist() if n.startswith("binaries/")} == {
            "linux64", "win64", "darwin64"}
    variable, command = run_line.split(" ", 1)
    proc = _twodof(*command.split()[3:], cwd=tmp_path, path=variable.split("=", 1)[1])
    assert proc.returncode == 0, proc.stderr
    native = pd.read_csv(tmp_path / "runs" / "lag_file" / "timeseries.csv")
    settled = native[native["time"] >= 0.3]["plant.y"]
    assert np.all(np.abs(settled - 20.0 / 21.0) <= 0.001)  # as in section 5


def test_a_model_file_that_cannot_be_built_says_why(tmp_path: Path) -> None:
    """A C file that computes otherwise is caught by the comparison; the rest is one line each."""
    _write_page(tmp_path)
    (tmp_path / FOLDER / "component.toml").unlink()
    c_file = tmp_path / FOLDER / f"{FOLDER}.c"
    right = "const double B[1] = {v[VR_K] / v[VR_T]};"
    assert right in c_file.read_text()
    wrong = "const double B[1] = {v[VR_K] / v[VR_T] * 1.0000001};"
    c_file.write_text(c_file.read_text().replace(right, wrong))
    model = tmp_path / FOLDER / f"{FOLDER}.py"
    proc = _twodof("build", str(model), "--dest", "fmus", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    (line,) = proc.stderr.strip().splitlines()[-1:]
    assert re.fullmatch(r"twodof: error: FirstOrderLag: the pythonfmu and the native FMU disagree: "
                        r"y(_exact)? differs after step \d+ \(t = [0-9.e-]+ s\): .* \(the C file "
                        r"must compute what the model file does\)", line), line
    lonely = tmp_path / "lonely.py"
    lonely.write_text(model.read_text().replace("INTERFACE = Interface(", "TABLE = Interface("))
    proc = _twodof("build", str(lonely), "--dest", "fmus", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].endswith(
        "defines no INTERFACE (a model file holds the model class and its interface table "
        "INTERFACE = Interface(name=...))")
    only_python = tmp_path / "python_only" / f"{FOLDER}.py"
    only_python.parent.mkdir()
    shutil.copyfile(model, only_python)
    proc = _twodof("build", str(only_python), "--dest", "fmus", "--backend", "native",
                   cwd=tmp_path)
    assert proc.returncode == 2 and "has no C file beside it" in proc.stderr
