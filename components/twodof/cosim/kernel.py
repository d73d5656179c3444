"""The compiled tick loop: the master's inner loop in C, built once per machine, run by blocks.

:class:`~twodof.cosim.master.Master` keeps the checks, the instances and everything that
happens between blocks of ticks (divergence limits, timeouts, sinks, Ctrl-C); a block of
ticks runs in ``twodof/native/kernel/tick_loop.c``, which calls each FMU's own
``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` (an FMI 3.0 slot: ``fmi3SetFloat64``/
``fmi3DoStep``/``fmi3GetFloat64``) through function pointers, so it works for any FMU and
for FMI 2.0 and 3.0 FMUs in one loop. It repeats the Python loop operation for operation,
so results are the same to the bit (tests run every shipped scenario both ways).

A wheel carries the kernel compiled for every platform of :data:`KERNEL_TARGETS`
(``twodof/prebuilt/kernel/<zig target>/``, :func:`twodof.locations.prebuilt_dir`), under a
name that hashes its sources, so it loads in a millisecond and nothing is compiled. Elsewhere
(a source checkout) it is compiled for this machine with the ``zig cc`` of the ``ziglang``
package (the ``build`` extra) on first use, into ``<user cache>/<version>/kernel/``. Where
it cannot be had (no ziglang, a platform zig does not target) the master falls back to the
Python loop, or, if the compiled loop was asked for by name, says why in one line.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import importlib.util
import logging
import platform
import subprocess
import sys
import tempfile
from ctypes import POINTER, c_double, c_int, c_longlong, c_uint, c_void_p
from pathlib import Path
from typing import Any

from twodof import __version__
from twodof.choices import ENGINES
from twodof.locations import prebuilt_dir, user_cache_dir

__all__ = ["ENGINES", "KERNEL_SOURCES", "KERNEL_TARGETS", "CompiledTicks",
           "KernelUnavailableError", "build_kernel", "host_target", "kernel_name", "load_kernel"]

_log = logging.getLogger("twodof")

#: The kernel's C sources (package data).
KERNEL_SOURCES = Path(__file__).resolve().parent.parent / "native" / "kernel"

_ABI = 4
_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fvisibility=hidden", "-Wall", "-Wextra",
          "-shared", "-s")


#: Platforms a wheel carries the kernel for: zig target → library suffix.
KERNEL_TARGETS: dict[str, str] = {
    "x86_64-linux-gnu.2.17": ".so", "aarch64-linux-gnu.2.17": ".so",
    "x86_64-windows-gnu": ".dll", "x86_64-macos.10.13": ".dylib", "aarch64-macos.11.0": ".dylib",
}


class KernelUnavailableError(RuntimeError):
    """The compiled tick loop cannot be built or loaded here; the message says why."""


def host_target() -> tuple[str, str] | None:
    """Return ``(zig target, library suffix)`` for this machine, or None if zig has none."""
    machine = platform.machine().lower()
    arch = {"x86_64": "x86_64", "amd64": "x86_64", "aarch64": "aarch64",
            "arm64": "aarch64"}.get(machine)
    if arch is None:
        return None
    if sys.platform.startswith("linux"):
        return f"{arch}-linux-gnu.2.17", ".so"
    if sys.platform == "win32":
        return f"{arch}-windows-gnu", ".dll"
    if sys.platform == "darwin":
        # the oldest macOS of each architecture (10.13 as the FMUs; arm64 began with 11.0)
        return f"{arch}-macos.{'10.13' if arch == 'x86_64' else '11.0'}", ".dylib"
    return None


class _Slot(ctypes.Structure):
    _fields_ = [("component", c_void_p), ("fmi3", c_int), ("set_real", c_void_p),
                ("do_step", c_void_p), ("get_real", c_void_p), ("set_float64", c_void_p),
                ("do_step3", c_void_p), ("get_float64", c_void_p), ("stride", c_longlong),
                ("period", c_double),
                ("n_in", c_longlong), ("in_vr", POINTER(c_uint)), ("in_buf", POINTER(c_double)),
                ("n_links", c_longlong), ("link_dst", POINTER(c_longlong)),
                ("link_src", POINTER(c_longlong)), ("n_scaled", c_longlong),
                ("scaled_dst", POINTER(c_longlong)), ("scaled_src", POINTER(c_longlong)),
                ("scale", POINTER(c_double)), ("offset", POINTER(c_double)),
                ("n_out", c_longlong), ("out_vr", POINTER(c_uint)), ("read", POINTER(c_double)),
                ("first", c_longlong), ("deferred", c_int), ("pending", POINTER(c_double))]


class _Loop(ctypes.Structure):
    _fields_ = [("n_slots", c_longlong), ("slots", POINTER(_Slot)), ("jacobi", c_int),
                ("n_columns", c_longlong), ("values", POINTER(c_double)),
                ("n_sources", c_longlong), ("sources", POINTER(c_double)),
                ("record", POINTER(c_double)), ("record_base", c_longlong),
                ("t0", c_double), ("h", c_double), ("budget", c_double), ("tick", c_longlong),
                ("failed_slot", c_longlong), ("failed_call", c_int), ("failed_status", c_int)]


def _sources_digest() -> str:
    digest = hashlib.sha256(f"{__version__}\0{_ABI}\0{' '.join(_FLAGS)}".encode())
    for path in sorted(KERNEL_SOURCES.glob("*.[ch]")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def kernel_name(suffix: str) -> str:
    """File name of the kernel library built from the sources installed now."""
    return f"twodof_tick_{_sources_digest()}{suffix}"


def build_kernel(target: str, directory: Path) -> Path:
    """Compile the kernel for the zig ``target`` into ``directory``; return the library.

    Parameters
    ----------
    target : str
        A key of :data:`KERNEL_TARGETS` (or any zig target with its suffix known there).
    directory : Path
        Where the library goes, created if needed (:func:`kernel_name` names it).

    Raises
    ------
    KernelUnavailableError
        ziglang is missing or the compile fails (one line).
    """
    library = Path(directory) / kernel_name(KERNEL_TARGETS[target])
    _compile(target, library)
    return library


def _compile(target: str, library: Path) -> None:
    """Compile the kernel for ``target`` into ``library`` (atomically: temp file, rename)."""
    if importlib.util.find_spec("ziglang") is None:
        raise KernelUnavailableError("the compiled loop is built with the zig compiler of "
                                     "the build extra: pip install 'twodof[build]'")
    library.parent.mkdir(parents=True, exist_ok=True)
    # compiled in a directory of its own (zig leaves an import library beside a DLL), then
    # renamed into place: a reader never sees a half-written library
    with tempfile.TemporaryDirectory(prefix=".building-", dir=library.parent) as work:
        tmp = Path(work) / library.name
        sources = sorted(str(p) for p in KERNEL_SOURCES.glob("*.c"))
        command = [sys.executable, "-m", "ziglang", "cc", "-target", target, *_FLAGS,
                   *(["-fPIC"] if "windows" not in target else []), *sources, "-o", str(tmp)]
        proc = subprocess.run(command, capture_output=True, text=True, check=False, cwd=work)
        if proc.returncode != 0:
            lines = [line for line in (proc.stderr + proc.stdout).splitlines() if line.strip()]
            reason = next((line for line in lines if "error" in line.lower()),
                          lines[0] if lines else f"exit status {proc.returncode}")
            raise KernelUnavailableError(f"zig cc for {target} failed: {reason.strip()}")
        tmp.replace(library)


@functools.cache
def load_kernel() -> Any:
    """Return the loaded kernel library, building it on first use.

    Raises
    ------
    KernelUnavailableError
        If this platform has no zig target, ziglang is missing, compiling fails, or the
        library does not load (one line saying which).
    """
    target = host_target()
    if target is None:
        raise KernelUnavailableError(f"no zig target for {sys.platform}/{platform.machine()}")
    triple, suffix = target
    name = kernel_name(suffix)
    shipped = prebuilt_dir()
    library = user_cache_dir() / __version__ / "kernel" / name
    if shipped is not None and (shipped / "kernel" / triple / name).is_file():
        library = shipped / "kernel" / triple / name  # the wheel's, from these sources
    elif not library.is_file():
        _log.info("building the compiled tick loop %s", library)
        try:
            _compile(triple, library)
        except OSError as exc:
            raise KernelUnavailableError(f"cannot write {library.parent}: {exc}") from None
    try:
        lib = ctypes.CDLL(str(library))
    except OSError as exc:
        raise KernelUnavailableError(f"cannot load {library}: {exc}") from None
    lib.twodof_tick_abi.restype = c_int
    lib.twodof_tick_abi.argtypes = []
    if lib.twodof_tick_abi() != _ABI:
        raise KernelUnavailableError(f"{library} has another layout version")
    lib.twodof_tick_run.restype = c_int
    lib.twodof_tick_run.argtypes = [POINTER(_Loop), c_longlong, c_longlong]
    return lib


def _array(ctype: Any, values: list[Any]) -> Any:
    return (ctype * max(1, len(values)))(*values)


def _address(function: Any) -> int:
    address = ctypes.cast(function, c_void_p).value
    assert address is not None
    return address


class CompiledTicks:
    """One run's loop as the kernel's structs, and a method to run blocks of ticks.

    Parameters
    ----------
    slots : sequence
        The master's run-time slots (:class:`twodof.cosim.master._Slot`), in execution
        order, started (their buffers and instances exist).
    values : ctypes array of c_double
        The shared value array (one entry per recorded column).
    record : numpy.ndarray, shape (rows, columns), float64, C-contiguous
        Where the rows are written: row ``i`` is tick ``base + i`` (see :meth:`rebase`).
    sources : numpy.ndarray, shape (rows, n_sources), float64, C-contiguous
        The precomputed sources, rows as for ``record``.
    t0, h : float
        Start time and base step [s].
    jacobi : bool
        Jacobi instead of Gauss-Seidel order.
    """

    def __init__(self, slots: Any, values: Any, record: Any, sources: Any, t0: float, h: float,
                 jacobi: bool):
        self._lib = load_kernel()
        self._keep: list[Any] = [record, sources]  # everything the structs point into
        structs = (_Slot * max(1, len(slots)))()
        for i, s in enumerate(slots):
            c = structs[i]
            c.component = s.c
            calls = (_address(s.set_real), _address(s.do_step), _address(s.get_real))
            c.fmi3 = int(bool(s.fmi3))
            if s.fmi3:
                c.set_float64, c.do_step3, c.get_float64 = calls
            else:
                c.set_real, c.do_step, c.get_real = calls
            c.stride, c.period = s.stride, s.period
            c.n_in, c.in_vr, c.in_buf = s.n_in, s.in_vr, s.in_buf
            arrays = [_array(c_longlong, [d for d, _ in s.links]),
                      _array(c_longlong, [src for _, src in s.links]),
                      _array(c_longlong, [d for d, _, _, _ in s.scaled]),
                      _array(c_longlong, [src for _, src, _, _ in s.scaled]),
                      _array(c_double, [f for _, _, f, _ in s.scaled]),
                      _array(c_double, [o for _, _, _, o in s.scaled])]
            self._keep += [s.in_vr, s.in_buf, s.out_vr, s.pending, *arrays]
            c.n_links, c.link_dst, c.link_src = len(s.links), arrays[0], arrays[1]
            c.n_scaled, c.scaled_dst, c.scaled_src = len(s.scaled), arrays[2], arrays[3]
            c.scale, c.offset = arrays[4], arrays[5]
            c.n_out, c.out_vr, c.read, c.first = s.n_out, s.out_vr, s.read_ptr, s.first
            c.deferred = int(bool(s.deferred))
            if s.pending is not None:
                c.pending = ctypes.cast(s.pending, POINTER(c_double))
        self._slots = structs
        loop = _Loop()
        loop.n_slots, loop.slots, loop.jacobi = len(slots), structs, int(jacobi)
        loop.n_columns, loop.values = len(values), ctypes.cast(values, POINTER(c_double))
        loop.n_sources = sources.shape[1]
        loop.sources = sources.ctypes.data_as(POINTER(c_double))
        loop.record = record.ctypes.data_as(POINTER(c_double))
        loop.record_base, loop.t0, loop.h, loop.budget, loop.tick = 0, t0, h, -1.0, -1
        self._loop = loop
        self._ref = ctypes.byref(loop)

    def rebase(self, base: int) -> None:
        """Say that row 0 of ``record`` and ``sources`` is now tick ``base``."""
        self._loop.record_base = base

    @property
    def tick(self) -> int:
        """The last tick whose row is recorded (-1 before the first)."""
        return int(self._loop.tick)

    def run(self, begin: int, end: int, budget: float | None = None
            ) -> tuple[int, str, int] | str | None:
        """Run ticks ``[begin, end)``, for at most ``budget`` seconds of wall clock.

        Returns
        -------
        tuple, str or None
            None if every tick ran; ``"budget"`` if the budget ran out after tick
            :attr:`tick`; else ``(slot index, call, status)`` of the call that failed at
            tick :attr:`tick`, the call by its FMI 2.0 name without the prefix
            (``"SetReal"``, ``"DoStep"``, ``"GetReal"``: the slot's instance names its
            version's function), or ``"terminateSimulation"`` / ``"earlyReturn"`` when an
            FMI 3.0 step stopped the run.
        """
        loop = self._loop
        loop.budget = -1.0 if budget is None else max(0.0, float(budget))
        code = self._lib.twodof_tick_run(self._ref, begin, end)
        if code == 0:
            return None
        if code == 2:
            return "budget"
        function = ("SetReal", "DoStep", "GetReal", "terminateSimulation",
                    "earlyReturn")[loop.failed_call]
        return int(loop.failed_slot), function, int(loop.failed_status)
