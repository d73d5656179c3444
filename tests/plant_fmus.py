"""Third-party-style plant FMUs for the tests, built from the C sources in ``tests/plants``.

The plants are written directly against the FMI 2.0 headers that fmpy ships, without the
project's own C glue (``components/twodof/native``): they stand in for FMUs from another
tool, with that tool's conventions (for instance outputs in degrees and rpm, not SI units).
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

PLANTS = Path(__file__).resolve().parent / "plants"

#: the folder of ``fmi2Functions.h``, ``fmi2FunctionTypes.h`` and ``fmi2TypesPlatform.h``
FMI2_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"

#: glibc 2.17 as the oldest supported Linux; IEEE arithmetic without fused multiply-adds,
#: so that the results are the same on every machine
_TARGET = "x86_64-linux-gnu.2.17"
_CFLAGS = ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off",
           "-Wall", "-Wextra"]


def build_dc_motor_deg_fmu(dest_dir: Path) -> Path:
    """Compile the ``dc_motor_deg`` plant for linux64 and package it as an FMU.

    The FMU holds ``modelDescription.xml``, ``binaries/linux64/dc_motor_deg.so`` and
    ``sources/dc_motor_deg.c``. The shared library is compiled with ``zig cc`` from the
    ``ziglang`` package, in a ``build_dc_motor_deg`` folder next to the FMU.

    Parameters
    ----------
    dest_dir : Path
        Directory the FMU is written to (created if missing).

    Returns
    -------
    Path
        ``dest_dir / "dc_motor_deg.fmu"``.

    Raises
    ------
    RuntimeError
        If compiling fails; the message holds the compiler's first error line.
    """
    name = "dc_motor_deg"
    src = PLANTS / name
    dest_dir = Path(dest_dir)
    work = dest_dir / f"build_{name}"
    work.mkdir(parents=True, exist_ok=True)
    library = work / f"{name}.so"
    command = [sys.executable, "-m", "ziglang", "cc", "-target", _TARGET, *_CFLAGS,
               "-I", str(FMI2_HEADERS), str(src / f"{name}.c"), "-o", str(library)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        lines = (result.stderr + result.stdout).splitlines()
        first = next((line for line in lines if "error" in line.lower()),
                     lines[0] if lines else f"exit status {result.returncode}")
        raise RuntimeError(f"compiling {name}.c for {_TARGET} failed: {first.strip()}")
    fmu = dest_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(src / "modelDescription.xml", "modelDescription.xml")
        archive.write(library, f"binaries/linux64/{name}.so")
        archive.write(src / f"{name}.c", f"sources/{name}.c")
    return fmu
