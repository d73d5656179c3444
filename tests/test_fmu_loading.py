"""Loading FMUs from hostile or broken input.

Bounded extraction, no extraction directory left on any exit path, pythonfmu FMUs that
share a module name, bad paths and archives.

The bad archives are crafted here from the built FMUs (``fmu_dir``); in-process tests
extract into a temporary directory of their own (``tmp_root``), subprocess tests get one
through ``TMPDIR``.
"""

from __future__ import annotations

import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import textwrap
import zipfile
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from ctypes import c_double, c_uint
from multiprocessing import get_context
from pathlib import Path

import pytest

from twodof.cosim import extraction
from twodof.cosim.extraction import extraction_limits, extraction_root
from twodof.cosim.fmu import FMUDescription, FMUInstance
from twodof.cosim.pool import InstancePool
from twodof.errors import FMULoadError

pytestmark = pytest.mark.fmu

MiB = 1 << 20
ROOT = Path(__file__).resolve().parent.parent


# -- helpers ---------------------------------------------------------------------------------

@pytest.fixture
def tmp_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Point this process's temporary directory (and so the extraction root) at tmp_path."""
    directory = tmp_path / "tmp"
    directory.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(directory))
    for name in (extraction.MAX_BYTES_VARIABLE, extraction.MAX_ENTRIES_VARIABLE):
        monkeypatch.delenv(name, raising=False)
    return directory


def _extractions(tmp: Path) -> list[Path]:
    root = tmp / f"twodof-extract-{os.getuid()}"
    return sorted(root.iterdir()) if root.is_dir() else []


def _rewrite(source: Path, dest: Path, *, drop: tuple[str, ...] = (),
             replace: dict[str, bytes] | None = None, add: dict[str, bytes] | None = None,
             edit: Callable[[str], str] | None = None) -> Path:
    """Copy the FMU ``source`` to ``dest`` with entries dropped, replaced or added.

    ``edit`` rewrites the text of ``modelDescription.xml``.
    """
    with zipfile.ZipFile(source) as zf:
        entries = {name: zf.read(name) for name in zf.namelist()}
    for name in drop:
        del entries[name]
    entries.update(replace or {})
    if edit is not None:
        entries["modelDescription.xml"] = edit(entries["modelDescription.xml"].decode()
                                               ).encode()
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in {**entries, **(add or {})}.items():
            zf.writestr(name, data)
    return dest


def _patch_declared_size(path: Path, member: str, size: int) -> None:
    """Make the archive's headers (central and local) declare ``size`` bytes for ``member``."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        local = zf.getinfo(member).header_offset
    assert data[local:local + 4] == b"PK\x03\x04"
    struct.pack_into("<I", data, local + 22, size)
    name = member.encode()
    start = 0
    while (start := data.find(b"PK\x01\x02", start)) >= 0:
        length = struct.unpack_from("<H", data, start + 28)[0]
        if data[start + 46:start + 46 + length] == name:
            struct.pack_into("<I", data, start + 24, size)
            break
        start += 4
    else:
        raise AssertionError(f"no central directory record of {member}")
    path.write_bytes(bytes(data))


def _bomb(fmu_dir: Path, dest: Path, size: int) -> Path:
    """Write a native QubeServo2 FMU with ``size`` bytes of zeros added (deflated)."""
    return _rewrite(fmu_dir / "native" / "QubeServo2.fmu", dest,
                    add={"resources/zeros.bin": bytes(size)})


def _error(call: Callable[[], object]) -> str:
    with pytest.raises(FMULoadError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message
    return message


# -- 1. bounded extraction -------------------------------------------------------------------

def test_a_zip_bomb_is_refused_before_anything_is_extracted(
        fmu_dir: Path, tmp_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bomb = _bomb(fmu_dir, tmp_path / "bomb.fmu", 4 * MiB)
    assert bomb.stat().st_size < MiB
    monkeypatch.setenv("TWODOF_MAX_FMU_BYTES", "1MiB")
    message = _error(lambda: FMUDescription(bomb))
    assert re.search(r"bomb\.fmu: the archive holds 4\.\d MiB uncompressed in \d+ entries, "
                     r"more than the 1\.0 MiB allowed \(TWODOF_MAX_FMU_BYTES\)", message)
    assert _extractions(tmp_root) == []


def test_the_default_limit_refuses_3_gib_with_the_numbers(fmu_dir: Path, tmp_root: Path,
                                                          tmp_path: Path) -> None:
    # declared, not written: the limit is judged on the archive's sizes before extracting
    path = _rewrite(fmu_dir / "native" / "QubeServo2.fmu", tmp_path / "big.fmu",
                    add={"resources/zeros.bin": bytes(1000)})
    _patch_declared_size(path, "resources/zeros.bin", 3 << 30)
    with zipfile.ZipFile(path) as zf:
        entries = len(zf.infolist())
    assert extraction_limits() == (2 << 30, 20_000)
    message = _error(lambda: FMUDescription(path))
    assert (f"big.fmu: the archive holds 3.0 GiB uncompressed in {entries} entries, more than "
            f"the 2.0 GiB allowed (TWODOF_MAX_FMU_BYTES); refusing to extract it") in message


def test_too_many_entries_are_refused(fmu_dir: Path, tmp_root: Path, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    path = _rewrite(fmu_dir / "native" / "QubeServo2.fmu", tmp_path / "many.fmu",
                    add={f"resources/f{i}.txt": b"x" for i in range(50)})
    monkeypatch.setenv("TWODOF_MAX_FMU_ENTRIES", "40")
    message = _error(lambda: FMUDescription(path))
    assert re.search(r"many\.fmu: the archive has \d+ entries, more than the 40 allowed "
                     r"\(TWODOF_MAX_FMU_ENTRIES\)", message)
    monkeypatch.setenv("TWODOF_MAX_FMU_ENTRIES", "20000")
    FMUDescription(path)


@pytest.mark.parametrize(("variable", "value"), [
    ("TWODOF_MAX_FMU_BYTES", "lots"), ("TWODOF_MAX_FMU_BYTES", "0"),
    ("TWODOF_MAX_FMU_BYTES", "-5"), ("TWODOF_MAX_FMU_BYTES", "1.5"),
    ("TWODOF_MAX_FMU_BYTES", "3 parsecs"), ("TWODOF_MAX_FMU_ENTRIES", "1e3"),
    ("TWODOF_MAX_FMU_ENTRIES", "2GiB"), ("TWODOF_MAX_FMU_ENTRIES", "0"),
])
def test_invalid_limits_are_refused_clearly(variable: str, value: str, fmu_dir: Path,
                                            tmp_root: Path, monkeypatch: pytest.MonkeyPatch
                                            ) -> None:
    monkeypatch.setenv(variable, value)
    message = _error(lambda: FMUDescription(fmu_dir / "native" / "PDController.fmu"))
    assert message.startswith(f"environment variable {variable} = {value!r} is not a positive")


@pytest.mark.parametrize(("value", "limit"), [
    ("1048576", MiB), ("512MiB", 512 * MiB), ("2 GiB", 2 << 30), ("1.5gib", 3 << 29),
    ("64KiB", 64 << 10), ("", 2 << 30)])
def test_limits_read_bytes_and_binary_units(value: str, limit: int,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TWODOF_MAX_FMU_BYTES", value)
    monkeypatch.setenv("TWODOF_MAX_FMU_ENTRIES", "7")
    assert extraction_limits() == (limit, 7)


def test_a_lying_header_is_caught_during_extraction(fmu_dir: Path, tmp_root: Path,
                                                    tmp_path: Path) -> None:
    path = _bomb(fmu_dir, tmp_path / "liar.fmu", 4 * MiB)
    _patch_declared_size(path, "resources/zeros.bin", 1000)
    description = FMUDescription(path)  # the declared sizes are small: it passes the check
    message = _error(description.extract)
    assert "liar.fmu: archive entry 'resources/zeros.bin'" in message
    assert re.search(r"does not match its header|inflates beyond", message)
    assert _extractions(tmp_root) == []  # nothing of it is left
    zeros = list(tmp_root.rglob("zeros.bin"))
    assert zeros == []


class _Endless:
    """A member that yields more than it declared (what a lying zip reader would give)."""

    def __init__(self, size: int):
        self.left = size

    def read(self, n: int) -> bytes:
        chunk = bytes(min(n, self.left))
        self.left -= len(chunk)
        return chunk


class _Sink:
    def __init__(self) -> None:
        self.written = 0

    def write(self, data: bytes) -> int:
        self.written += len(data)
        return len(data)


def test_the_running_byte_count_stops_a_member_beyond_its_declared_size() -> None:
    sink = _Sink()
    message = _error(lambda: extraction.copy_bounded(
        _Endless(10 * MiB), sink, Path("x.fmu"), "big", declared=3 * MiB, budget=1 << 40))
    assert "x.fmu: archive entry 'big' inflates beyond the 3145728 bytes its header declares" \
        in message
    assert sink.written <= 3 * MiB


def test_the_running_byte_count_stops_at_the_limit() -> None:
    sink = _Sink()
    message = _error(lambda: extraction.copy_bounded(
        _Endless(10 * MiB), sink, Path("x.fmu"), "big", declared=10 * MiB, budget=2 * MiB))
    assert "passed the TWODOF_MAX_FMU_BYTES limit" in message
    assert sink.written <= 2 * MiB


def test_an_fmu_replaced_after_its_check_is_checked_again_when_extracted(
        fmu_dir: Path, tmp_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "Qube.fmu"
    path.write_bytes((fmu_dir / "native" / "QubeServo2.fmu").read_bytes())
    description = FMUDescription(path)
    _bomb(fmu_dir, tmp_path / "bomb.fmu", 4 * MiB).replace(path)
    monkeypatch.setenv("TWODOF_MAX_FMU_BYTES", "2MiB")
    assert "more than the 2.0 MiB allowed" in _error(description.extract)
    monkeypatch.delenv("TWODOF_MAX_FMU_BYTES")
    _rewrite(fmu_dir / "native" / "QubeServo2.fmu", path,
             edit=lambda xml: xml.replace('author="', 'author="someone else, '))
    assert "changed since it was checked" in _error(description.extract)
    assert _extractions(tmp_root) == []


def test_the_cli_prints_one_line_for_a_bomb_and_for_a_bad_limit(fmu_dir: Path,
                                                                tmp_path: Path) -> None:
    bomb = _bomb(fmu_dir, tmp_path / "bomb.fmu", 4 * MiB)
    scenario = tmp_path / "bomb.toml"
    scenario.write_text(textwrap.dedent(f"""\
        [simulation]
        step = 0.002
        stop_time = 0.01

        [fmus.plant]
        fmu = "{bomb}"
        role = "plant"

        [sources.v]
        kind = "step"
        amplitude = 1.0

        [[connections]]
        from = "v"
        to = "plant.v_m"
        """))
    for limit, expected in (("1MiB", r"bomb\.fmu: the archive holds 4\.\d MiB uncompressed"),
                            ("huge", r"TWODOF_MAX_FMU_BYTES = 'huge' is not a positive")):
        env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir), "TWODOF_MAX_FMU_BYTES": limit,
               "TMPDIR": str(tmp_path)}
        proc = subprocess.run([sys.executable, "-m", "twodof", "check", str(scenario)],
                              capture_output=True, text=True, env=env, check=False)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2, proc.stderr
        assert len(lines) == 1 and lines[0].startswith("twodof: error: "), proc.stderr
        assert re.search(expected, lines[0]), lines[0]


# -- 2. extraction directories never leak ----------------------------------------------------

_CHILD = """\
import signal, sys, time
from twodof.cosim.fmu import FMUDescription
mode = sys.argv[2]
if mode == "own-handler":
    def handler(signum, frame):
        print("own handler", flush=True)
        sys.exit(3)
    signal.signal(signal.SIGTERM, handler)
description = FMUDescription(sys.argv[1])
print(description.extract(), flush=True)
if mode == "raise":
    raise RuntimeError("boom")
if mode in ("sleep", "own-handler"):
    time.sleep(60)
"""


def _child(fmu: Path, tmp: Path, mode: str) -> tuple[subprocess.Popen[str], Path]:
    """Start a process that extracts ``fmu`` under ``tmp``; return it and its directory."""
    env = {**os.environ, "TMPDIR": str(tmp)}
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(fmu), mode], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    assert line, proc.communicate()[1]
    directory = Path(line)
    assert (directory / "modelDescription.xml").is_file()
    assert directory.parent == tmp / f"twodof-extract-{os.getuid()}"
    assert directory.name.startswith(f"{proc.pid}-")
    return proc, directory


@pytest.mark.parametrize("mode", ["exit", "raise"])
def test_an_exiting_process_removes_its_extractions(mode: str, fmu_dir: Path,
                                                    tmp_path: Path) -> None:
    proc, directory = _child(fmu_dir / "native" / "PDController.fmu", tmp_path, mode)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (0 if mode == "exit" else 1)
    assert ("RuntimeError: boom" in err) == (mode == "raise")
    assert not directory.exists()


def test_sigterm_removes_the_extractions_and_still_kills(fmu_dir: Path, tmp_path: Path) -> None:
    proc, directory = _child(fmu_dir / "native" / "PDController.fmu", tmp_path, "sleep")
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGTERM  # the parent sees the same death as before
    assert not directory.exists()


def test_a_sigterm_handler_of_the_host_is_kept(fmu_dir: Path, tmp_path: Path) -> None:
    proc, directory = _child(fmu_dir / "native" / "PDController.fmu", tmp_path, "own-handler")
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert "own handler" in out and proc.returncode == 3
    assert not directory.exists()  # its orderly exit ran the atexit hook


def test_a_killed_process_extraction_is_removed_by_the_next_extraction(
        fmu_dir: Path, tmp_root: Path) -> None:
    proc, stale = _child(fmu_dir / "native" / "PDController.fmu", tmp_root, "sleep")
    proc.kill()
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert stale.is_dir()  # nothing ran in the killed process
    root = stale.parent
    unrelated = root / "notes"  # not an extraction: left alone
    unrelated.mkdir()
    live = root / f"{os.getppid()}-{extraction._NAMESPACE}-alive"
    live.mkdir()  # a process that exists
    other_namespace = root / f"{proc.pid}-1-elsewhere"
    other_namespace.mkdir()  # another pid namespace (a container): its pids are not ours
    description = FMUDescription(fmu_dir / "native" / "PDController.fmu")
    own = description.extract()
    assert not stale.exists()
    assert own.is_dir() and own.parent == root and own.name.startswith(f"{os.getpid()}-")
    assert unrelated.is_dir() and live.is_dir() and other_namespace.is_dir()
    description.cleanup()
    assert not own.exists()


def test_the_extraction_root_must_be_a_directory_of_ours(fmu_dir: Path, tmp_root: Path,
                                                         tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    extraction_root().symlink_to(elsewhere)
    description = FMUDescription(fmu_dir / "native" / "PDController.fmu")
    assert "is not a directory of yours" in _error(description.extract)
    assert list(elsewhere.iterdir()) == []


def _extract_in_worker(fmu: str, tmp: str) -> str:
    tempfile.tempdir = tmp
    description = FMUDescription(Path(fmu))
    return str(description.extract())  # never cleaned up: the worker's exit must do it


def test_a_process_pool_worker_removes_its_extractions(fmu_dir: Path, tmp_path: Path) -> None:
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        directory = Path(pool.submit(_extract_in_worker,
                                     str(fmu_dir / "native" / "PDController.fmu"),
                                     str(tmp_path)).result(timeout=120))
        assert directory.is_dir()
    assert not directory.exists()


# -- 3. pythonfmu FMUs with the same module name ---------------------------------------------

_CONST_SLAVE = '''\
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ConstSlave(Fmi2Slave):
    """Output a constant."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = {value}
        return True
'''


@pytest.fixture(scope="module")
def twin_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[float, Path]:
    """Two pythonfmu FMUs from scripts of one file name (one module name, one class name)."""
    from pythonfmu.builder import FmuBuilder

    fmus = {}
    for value in (1.0, 2.0):
        base = tmp_path_factory.mktemp(f"twin_{value:g}")
        script = base / "src" / "const_slave.py"
        script.parent.mkdir()
        script.write_text(_CONST_SLAVE.format(value=value))
        try:
            fmus[value] = FmuBuilder.build_FMU(script, dest=base / "out")
        finally:  # the builder imports the script: forget it, as twodof's builder does
            sys.modules.pop("const_slave", None)
            while str(script.parent) in sys.path:
                sys.path.remove(str(script.parent))
    return fmus


def _output(instance: FMUInstance, t: float) -> float:
    assert instance.do_step(instance.component, t, 0.1, 1) == 0
    vr, out = (c_uint * 1)(0), (c_double * 1)()
    assert instance.get_real(instance.component, vr, 1, out) == 0
    return out[0]


@pytest.fixture
def instances() -> Iterator[list[FMUInstance]]:
    """Instances a test creates, closed at its end."""
    made: list[FMUInstance] = []
    yield made
    for instance in made:
        instance.close()


def _start(description: FMUDescription, name: str, made: list[FMUInstance]) -> FMUInstance:
    instance = FMUInstance(description, name)
    made.append(instance)
    instance.initialize(0.0, {})
    return instance


@pytest.mark.parametrize("first", [1.0, 2.0])
def test_pythonfmu_fmus_sharing_a_module_name_run_their_own_code(
        first: float, twin_fmus: dict[float, Path], tmp_root: Path,
        instances: list[FMUInstance]) -> None:
    second = 3.0 - first
    descriptions = {v: FMUDescription(twin_fmus[v]) for v in (first, second)}
    assert {d.python_module for d in descriptions.values()} == {"const_slave"}
    a = _start(descriptions[first], "a", instances)
    b = _start(descriptions[second], "b", instances)  # while the first one's instance lives
    assert (_output(a, 0.0), _output(b, 0.0)) == (first, second)
    again = _start(descriptions[first], "again", instances)
    assert (_output(again, 0.0), _output(a, 0.1), _output(b, 0.1)) == (first, first, second)
    b.reinitialize(0.0, {})  # fmi2Reset makes a new slave from the class it holds
    assert _output(b, 0.0) == second
    for instance in instances:
        instance.close()
    for description in descriptions.values():
        description.cleanup()
    assert not [p for p in sys.path if p.startswith(str(tmp_root))]
    assert _extractions(tmp_root) == []


def test_the_pool_keeps_twin_fmus_apart(twin_fmus: dict[float, Path], tmp_root: Path) -> None:
    pool = InstancePool()
    try:
        for _ in range(2):  # the second round reuses the instances (fmi2Reset)
            used = []
            for value, name in ((1.0, "one"), (2.0, "two")):
                instance, reuse = pool.acquire(pool.description(twin_fmus[value]), name)
                if reuse:
                    instance.reinitialize(0.0, {})
                else:
                    instance.initialize(0.0, {})
                assert _output(instance, 0.0) == value
                used.append(instance)
            for instance in used:
                pool.release(instance)
    finally:
        pool.close()


def test_a_host_module_of_the_same_name_neither_hides_the_fmus_code_nor_is_lost(
        twin_fmus: dict[float, Path], tmp_root: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, instances: list[FMUInstance]) -> None:
    import importlib.util

    source = tmp_path / "host" / "const_slave.py"
    source.parent.mkdir()
    source.write_text(_CONST_SLAVE.format(value=7.0))
    spec = importlib.util.spec_from_file_location("const_slave", source)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, "const_slave", module)
    descriptions = [FMUDescription(twin_fmus[v]) for v in (1.0, 2.0)]
    one = _start(descriptions[0], "one", instances)
    two = _start(descriptions[1], "two", instances)
    assert (_output(one, 0.0), _output(two, 0.0)) == (1.0, 2.0)
    assert sys.modules["const_slave"] is module  # the host's module is back
    for description in descriptions:
        description.cleanup()


def test_the_same_fmu_extracted_again_reuses_its_modules(
        twin_fmus: dict[float, Path], tmp_root: Path, instances: list[FMUInstance]) -> None:
    first = FMUDescription(twin_fmus[1.0])
    assert _output(_start(first, "a", instances), 0.0) == 1.0
    module = sys.modules["const_slave"]
    first.cleanup()  # a run without a pool: the next run extracts the FMU again
    again = FMUDescription(twin_fmus[1.0])
    assert _output(_start(again, "b", instances), 0.0) == 1.0
    assert sys.modules["const_slave"] is module  # same code: nothing loaded twice
    other = FMUDescription(twin_fmus[2.0])
    assert _output(_start(other, "c", instances), 0.0) == 2.0
    assert sys.modules["const_slave"] is not module
    again.cleanup()
    other.cleanup()


# -- 4. bad paths and archives ---------------------------------------------------------------

def test_a_symlink_loop_is_refused(tmp_path: Path) -> None:
    loop = tmp_path / "loop.fmu"
    loop.symlink_to(loop)
    assert _error(lambda: FMUDescription(loop)) == f"{loop}: the FMU path is a symbolic link loop"
    assert "symbolic link loop" in _error(lambda: InstancePool().description(loop))


def test_a_directory_a_dangling_link_and_a_fifo_are_refused(tmp_path: Path) -> None:
    directory = tmp_path / "unpacked.fmu"
    directory.mkdir()
    assert _error(lambda: FMUDescription(directory)) == (
        f"{directory} is a directory, not an FMU file (an FMU is a .fmu zip archive)")
    dangling = tmp_path / "gone.fmu"
    dangling.symlink_to(tmp_path / "nowhere.fmu")
    assert _error(lambda: FMUDescription(dangling)) == (
        f"no such FMU file: {dangling} (a dangling symbolic link)")
    fifo = tmp_path / "pipe.fmu"
    os.mkfifo(fifo)
    assert "is not a regular file" in _error(lambda: FMUDescription(fifo))  # no hang


@pytest.mark.parametrize("identifier", ["../evil", "a/b", "a\\b", "..", "", "x\0y",
                                        "/abs", "c:evil"])
def test_a_model_identifier_that_is_a_path_is_refused(identifier: str, fmu_dir: Path,
                                                      tmp_root: Path, tmp_path: Path) -> None:
    path = _rewrite(fmu_dir / "native" / "PDController.fmu", tmp_path / "evil.fmu",
                    edit=lambda xml: xml.replace('modelIdentifier="PDController"',
                                                 f'modelIdentifier="{identifier}"'))
    if identifier == "x\0y":  # XML cannot hold a NUL: the model description is refused
        assert "evil.fmu" in _error(lambda: FMUDescription(path))
        return
    message = _error(lambda: FMUDescription(path))
    assert f"modelIdentifier {identifier!r} is not a plain file name" in message
    assert _extractions(tmp_root) == []  # refused before anything touched the file system


def test_a_missing_binary_names_the_platform_folders_found(fmu_dir: Path,
                                                           tmp_path: Path) -> None:
    source = fmu_dir / "native" / "PDController.fmu"
    no_linux = _rewrite(source, tmp_path / "no_linux.fmu",
                        drop=("binaries/linux64/PDController.so",))
    assert _error(lambda: FMUDescription(no_linux)) == (
        f"{no_linux}: no binaries/linux64/PDController.so in the archive, the binary this "
        f"platform (linux64) needs; the archive has binaries for darwin64, win64 only")
    other_name = _rewrite(source, tmp_path / "other_name.fmu",
                          drop=("binaries/linux64/PDController.so",),
                          add={"binaries/linux64/Controller.so": b"\x7fELF"})
    assert "binaries/linux64/ holds Controller.so" in _error(lambda: FMUDescription(other_name))
    with zipfile.ZipFile(source) as zf:
        binaries = [n for n in zf.namelist() if n.startswith("binaries/")]
    sources_only = _rewrite(source, tmp_path / "sources_only.fmu", drop=tuple(binaries))
    assert "the archive has no binaries" in _error(lambda: FMUDescription(sources_only))


def _set_vr(name: str, vr: int) -> Callable[[str], str]:
    def edit(xml: str) -> str:
        new, n = re.subn(rf'(name="{name}" valueReference=")\d+"', rf'\g<1>{vr}"', xml)
        assert n == 1
        return new
    return edit


def test_two_settable_variables_on_one_value_reference_are_refused(fmu_dir: Path,
                                                                   tmp_path: Path) -> None:
    source = fmu_dir / "native" / "PDController.fmu"
    alias = _rewrite(source, tmp_path / "alias.fmu", edit=_set_vr("Kd", 0))  # Kp is 0
    assert _error(lambda: FMUDescription(alias)) == (
        f"{alias}: variables 'Kp' (parameter) and 'Kd' (parameter) share valueReference 0 "
        f"(Real): they are one value, and setting both would silently keep only one; "
        f"refusing the FMU")
    mixed = _rewrite(source, tmp_path / "mixed.fmu", edit=_set_vr("r", 0))  # input and Kp
    assert "'Kp' (parameter) and 'r' (input) share valueReference 0" in _error(
        lambda: FMUDescription(mixed))
    # an alias of which at most one can be set is legal FMI: a local showing the output
    shown = _rewrite(source, tmp_path / "shown.fmu", edit=_set_vr("ydot_f", 7))
    description = FMUDescription(shown)
    assert description.variables["ydot_f"].vr == description.variables["u"].vr == 7


def test_a_variable_name_declared_twice_is_refused(fmu_dir: Path, tmp_path: Path) -> None:
    path = _rewrite(fmu_dir / "native" / "PDController.fmu", tmp_path / "twice.fmu",
                    edit=lambda xml: xml.replace('name="Kd"', 'name="Kp"'))
    assert _error(lambda: FMUDescription(path)) == (
        f"{path}: variable 'Kp' is declared twice in modelDescription.xml")


def test_a_slave_module_that_is_no_module_of_the_fmu_is_refused(fmu_dir: Path,
                                                               tmp_path: Path) -> None:
    source = fmu_dir / "PDController.fmu"
    for text, expected in ((b"../../evil", "names '../../evil', not a module name"),
                           (b"json", "names 'json', not a module name"),
                           (b"missing_module", "has no resources/missing_module.py")):
        path = _rewrite(source, tmp_path / "slave.fmu",
                        replace={"resources/slavemodule.txt": text})
        assert expected in _error(lambda p=path: FMUDescription(p))


def test_built_fmus_still_load_and_run(fmu_dir: Path, tmp_root: Path,
                                       instances: list[FMUInstance]) -> None:
    for path in (fmu_dir / "native" / "PDController.fmu", fmu_dir / "PDController.fmu"):
        description = FMUDescription(path)
        instance = _start(description, "pd", instances)
        assert instance.do_step(instance.component, 0.0, 0.002, 1) == 0
        instance.close()
        description.cleanup()
    assert _extractions(tmp_root) == []
