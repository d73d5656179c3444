"""Build the native (C99) FMU of a component: the same FMU as the pythonfmu one, no Python.

A native FMU is the shared layer ``twodof/native/common/`` (instance, call sequence, checks,
FMU state; the same for both FMI versions), the entry points of one FMI version
(``fmi2/twodof_fmi2.c`` or ``fmi3/twodof_fmi3.c``), the numerics ``twodof/native/numerics.c``
and one component file (``qube_servo2.c``), plus a C header generated here from the
component's interface table (:class:`twodof.models.interface.Interface`, the same table the
pythonfmu slave reads): value references, types, start values, ranges and the
limit/quantization wiring. The header is generated at build time and never committed, so C
and Python cannot drift. An FMI 3.0 FMU (``fmi_version=3``) adds a second generated header,
its array layout (:func:`twodof.models.interface.fmi3_variables`), and carries the FMI 2.0
GUID as its ``instantiationToken``: the same header, the same code, the same bits.

The build is reproducible: the GUID is a UUID-5 over the FMI 2.0 sources, the generated header
and the model description (computed before compiling, since the binaries embed it and check it
in ``fmi2Instantiate`` and ``fmi3InstantiateCoSimulation``), the compilers run on relative
paths without debug information, and the archive is written with sorted entries and fixed
timestamps (:func:`twodof.fmu.archive.write_fmu_archive`).

Binaries are compiled with ``zig cc`` from the ``ziglang`` package (``python -m ziglang cc``)
for Linux (glibc 2.17 and later), Windows (x86_64, UCRT) and macOS (x86_64). The C sources go
into ``sources/`` with ``<SourceFiles>`` (FMI 3.0: ``sources/buildDescription.xml``), so
``fmpy compile`` can rebuild the FMU elsewhere.

A component registered from outside twodof (:mod:`twodof.fmu.registry`) is built the same
way: its own C file, from its folder, beside the shared layer, and the header generated from
the ``INTERFACE`` of its model file.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, tostring

from .. import __version__
from ..models.components import COMPONENTS, native_source, snake_name
from ..models.interface import (
    Interface,
    InterfaceVariable,
    Parameter,
    fmi3_time_variable,
    fmi3_variables,
)
from .archive import BUILD_INFO_ENTRY, write_fmu_archive
from .component_model import component_interface
from .model_description import model_description
from .model_description3 import fmi3_build_description, fmi3_model_description
from .registry import component, components

__all__ = [
    "DEFAULT_TARGETS",
    "FMI2_CS_FUNCTIONS",
    "FMI3_FUNCTIONS",
    "FMI3_TARGETS",
    "FMI_VERSIONS",
    "NATIVE_COMPONENTS",
    "NATIVE_DIR",
    "PLATFORMS",
    "TARGETS",
    "NativeBuildError",
    "build_native_fmu",
    "compiler_installed",
    "fmi3_variables_header",
    "host_targets",
    "interface_header",
    "native_components",
    "native_interface",
    "native_sources",
    "sources_digest",
    "targets_of",
    "zig_version",
]

#: The C sources of every native FMU, under the package (package data).
NATIVE_DIR = Path(__file__).resolve().parent.parent / "native"

#: Native components: model identifier → its C file under :data:`NATIVE_DIR` (every built-in
#: component has one; named by :mod:`twodof.models.components`). :func:`native_components`
#: adds the registered ones.
NATIVE_COMPONENTS: dict[str, str] = {name: native_source(name) for name in COMPONENTS}


def native_components() -> dict[str, Path]:
    """Every component with a native FMU, by name: its C file, built-in ones first.

    Raises
    ------
    twodof.fmu.registry.ComponentError
        A registration that cannot be used (one line naming it).
    """
    return {name: item.native for name, item in components().items() if item.native is not None}

#: The FMI versions a native FMU is built for.
FMI_VERSIONS = (2, 3)

#: The shared part of every native FMU, relative to :data:`NATIVE_DIR`: the numerics and the
#: version-neutral layer (``common/``), then each FMI version's entry points.
_LAYER_FILES = (
    "twodof_component.h",
    "numerics.h",
    "numerics.c",
    "filters.h",
    "filters.c",
    "common/twodof_instance.h",
    "common/twodof_instance.c",
    "common/twodof_format.c",
    "common/twodof_model.c",
)
_VERSION_FILES = {2: ("fmi2/twodof_fmi2.c",), 3: ("fmi3/twodof_fmi3.c",)}

#: The FMI headers of each version, copied from fmpy's ``c-code`` folder at build time
#: (BSD-2-Clause, license text inside each file).
_FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}

#: The generated FMI 3.0 layout header (included by ``fmi3/twodof_fmi3.c`` only).
FMI3_LAYOUT_HEADER = "twodof_fmi3_variables.h"

#: zig target → (FMI 2.0 ``binaries/`` folder, file suffix). FMI 2.0 names no folder for
#: arm64 macOS (only darwin32/darwin64; FMI 3 adds aarch64-darwin), so ``aarch64-macos``
#: is not built: an FMI 2.0 importer would not look for it.
#:
#: The darwin64 binaries declare macOS 10.13 (High Sierra) as their minimum, the oldest the
#: Intel Macs still in use run and one zig's bundled macOS libc builds for (its default,
#: ``x86_64-macos`` alone, is the newest release: 15.0 with zig 0.17). The FMUs call only the C
#: standard library, nothing newer. Linux: glibc 2.17 (manylinux2014).
TARGETS: dict[str, tuple[str, str]] = {
    "x86_64-linux-gnu.2.17": ("linux64", ".so"),
    "x86_64-windows-gnu": ("win64", ".dll"),
    "x86_64-macos.10.13": ("darwin64", ".dylib"),
}
#: The oldest macOS a darwin64 binary runs on (what its LC_VERSION_MIN_MACOSX says).
MACOS_MINIMUM = "10.13"
#: FMI 2.0 platform folder → zig target: what ``--platforms linux64,win64`` names.
PLATFORMS: dict[str, str] = {folder: target for target, (folder, _) in TARGETS.items()}
#: zig target → (FMI 3.0 ``binaries/`` folder, file suffix): the same three targets as
#: :data:`TARGETS` (so ``targets`` and ``--platforms`` mean the same for both versions),
#: under FMI 3.0's ``<arch>-<os>`` folder names.
_FMI3_FOLDERS = {"linux64": "x86_64-linux", "win64": "x86_64-windows",
                 "darwin64": "x86_64-darwin"}
FMI3_TARGETS: dict[str, tuple[str, str]] = {
    target: (_FMI3_FOLDERS[folder], suffix) for target, (folder, suffix) in TARGETS.items()}
_BINARY_FOLDERS = {2: TARGETS, 3: FMI3_TARGETS}


def host_targets() -> tuple[str, ...]:
    """Return the zig target of this machine's FMI 2.0 platform, or none if it has none.

    Returns
    -------
    tuple of str
        ``("x86_64-linux-gnu.2.17",)`` on x86_64 Linux, the win64 or darwin64 target on
        x86_64 Windows or macOS, and ``()`` where FMI 2.0 names no platform folder (arm64).
    """
    machine = platform.machine().lower()
    if machine not in ("x86_64", "amd64"):
        return ()
    folder = {"linux": "linux64", "win32": "win64", "darwin": "darwin64"}.get(
        "linux" if sys.platform.startswith("linux") else sys.platform)
    return (PLATFORMS[folder],) if folder else ()


def targets_of(platforms: str | Sequence[str] | None) -> tuple[str, ...]:
    """Turn ``--platforms`` (``host``, ``all`` or FMI folders) into zig targets.

    Parameters
    ----------
    platforms : str or sequence of str or None
        ``None`` or ``"host"``: this machine's platform; ``"all"``: linux64, win64 and
        darwin64; else FMI 2.0 platform folders (``"linux64,win64"`` or a list).

    Returns
    -------
    tuple of str
        Keys of :data:`TARGETS`, in its order.

    Raises
    ------
    ValueError
        One line naming an unknown platform, or a host FMI 2.0 names no folder for.
    """
    if platforms is None or platforms == "host":
        found = host_targets()
        if not found:
            raise ValueError(f"FMI 2.0 names no binaries folder for this machine "
                             f"({sys.platform}/{platform.machine()}): give --platforms "
                             f"{','.join(PLATFORMS)}")
        return found
    if platforms == "all":
        return tuple(TARGETS)
    names = [p.strip() for p in (platforms.split(",") if isinstance(platforms, str)
                                 else platforms) if p.strip()]
    unknown = [p for p in names if p not in PLATFORMS]
    if unknown or not names:
        raise ValueError(f"unknown platform {', '.join(unknown) or '(none)'}: give host, all "
                         f"or some of {', '.join(PLATFORMS)}")
    return tuple(t for t in TARGETS if TARGETS[t][0] in names)


#: What a build compiles when it is not told: this machine's platform alone (``--platforms``
#: adds the others; the wheel carries all three, :func:`twodof.locations.prebuilt_dir`).
DEFAULT_TARGETS: tuple[str, ...] = host_targets() or tuple(TARGETS)

#: Flags of every compile. No FMA contraction: the results must not depend on the compiler.
#: ``-s`` (no symbols, no debug information) keeps paths out of the binaries.
_CFLAGS = ("-std=c99", "-O2", "-fvisibility=hidden", "-ffp-contract=off", "-Wall", "-Wextra",
           "-DNDEBUG", "-shared", "-s")

#: Every function of the FMI 2.0 Co-Simulation API, all exported by a native FMU.
FMI2_CS_FUNCTIONS: tuple[str, ...] = (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
)

#: Every function of FMI 3.0 (``fmi3Functions.h``), all exported by an FMI 3.0 native FMU:
#: those of Co-Simulation work, the others return fmi3Error (Model Exchange and Scheduled
#: Execution instantiation return NULL).
FMI3_FUNCTIONS: tuple[str, ...] = (
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode",
    "fmi3Terminate", "fmi3Reset", "fmi3GetFloat32", "fmi3GetFloat64", "fmi3GetInt8",
    "fmi3GetUInt8", "fmi3GetInt16", "fmi3GetUInt16", "fmi3GetInt32", "fmi3GetUInt32",
    "fmi3GetInt64", "fmi3GetUInt64", "fmi3GetBoolean", "fmi3GetString", "fmi3GetBinary",
    "fmi3GetClock", "fmi3SetFloat32", "fmi3SetFloat64", "fmi3SetInt8", "fmi3SetUInt8",
    "fmi3SetInt16", "fmi3SetUInt16", "fmi3SetInt32", "fmi3SetUInt32", "fmi3SetInt64",
    "fmi3SetUInt64", "fmi3SetBoolean", "fmi3SetString", "fmi3SetBinary", "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies", "fmi3GetFMUState",
    "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState", "fmi3DeserializeFMUState", "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal", "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep",
    "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition",
)

_GUID_PLACEHOLDER = ""
_GUID_RE = re.compile(rb'guid="[^"]*"')
_C_TYPES = {"Real": "TWODOF_REAL", "Integer": "TWODOF_INTEGER", "Boolean": "TWODOF_BOOLEAN"}
_C_CAUSALITIES = {"parameter": "TWODOF_PARAMETER",
                  "calculatedParameter": "TWODOF_CALCULATED_PARAMETER",
                  "input": "TWODOF_INPUT", "output": "TWODOF_OUTPUT", "local": "TWODOF_LOCAL"}


#: What building a native FMU says where the compiler is missing: the extra that brings it.
BUILD_EXTRA_MISSING = ("compiling native FMUs needs the zig compiler of the build extra: "
                       "pip install 'twodof[build]'")


class NativeBuildError(RuntimeError):
    """Building a native FMU failed; one line naming the component, target and cause."""


# -- the interface as C ------------------------------------------------------------------------


def native_interface(name: str) -> Interface:
    """Return the interface table of the component ``name``, built in or registered.

    Parameters
    ----------
    name : str
        A key of :func:`native_components` (the model identifier).

    Returns
    -------
    Interface
        The table beside its model (:func:`twodof.fmu.component_model.component_interface`),
        the one its pythonfmu slave declares too.

    Raises
    ------
    KeyError
        If ``name`` has no native component.
    twodof.fmu.registry.ComponentError
        A registered component whose model file cannot be used.
    """
    return component_interface(name)


def _identifier(name: str) -> str:
    """Return a C identifier for an FMI name: ``K.num[1]`` → ``K_num_1_``."""
    return re.sub(r"\W", "_", name)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(value: float | int | bool) -> str:
    """Return a C literal of the double ``float(value)`` that reads back exactly."""
    x = float(value)
    if x != x:
        raise ValueError("NaN has no place in an interface table")
    if x in (float("inf"), float("-inf")):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def _range_text(spec: Parameter) -> str:
    """Print the range as slave.py does: ``f"[{lo}, {hi}]"``, ±inf for a missing bound."""
    lo = -float("inf") if spec.minimum is None else spec.minimum
    hi = float("inf") if spec.maximum is None else spec.maximum
    return f"[{lo}, {hi}]"


def _variable_row(var: InterfaceVariable) -> str:
    spec = var.spec
    if isinstance(spec, Parameter):
        lo = "-INFINITY" if spec.minimum is None else _c_double(spec.minimum)
        hi = "INFINITY" if spec.maximum is None else _c_double(spec.maximum)
        infinite, text = int(spec.allow_infinite), _c_string(_range_text(spec))
    else:
        lo, hi, infinite, text = "-INFINITY", "INFINITY", 0, '""'
    tunable = int(var.variability == "tunable")
    return (f"    {{{_c_string(spec.name)}, {_C_TYPES[var.type]}, "
            f"{_C_CAUSALITIES[var.causality]}, {_c_double(spec.start)}, {lo}, {hi}, {infinite}, "
            f"{tunable}, {text}}},")


def interface_header(interface: Interface, header: str, guid: str,
                     defines: Mapping[str, str] | None = None) -> str:
    """Write the C header of a component from its interface table.

    Parameters
    ----------
    interface : Interface
        The component's table.
    header : str
        File name of the header (``qube_servo2_interface.h``), for the include guard.
    guid : str
        The FMU's GUID, embedded as ``TWODOF_GUID`` and checked by ``fmi2Instantiate`` (and,
        as the instantiationToken, by ``fmi3InstantiateCoSimulation``).
    defines : mapping of str to str, optional
        Further ``#define NAME VALUE`` lines the component's C file needs (the dimensions
        of an exported system, ``LTI_NX``), written after the value references.

    Returns
    -------
    str
        ``VR_<name>`` value references, ``IN_<input>`` indices and the static
        ``twodof_interface`` table that ``twodof_component.h`` describes.

    Raises
    ------
    ValueError
        If two names map to the same C identifier.
    """
    if len(guid) >= 48:  # TwodofSnapshot.guid holds 47 characters
        raise ValueError(f"{interface.name}: GUID {guid!r} is too long")
    variables = interface.variables()
    macros = [_identifier(v.name) for v in variables]
    if len(set(macros)) != len(macros):
        raise ValueError(f"{interface.name}: variable names collide as C identifiers: {macros}")
    guard = _identifier(header).upper()
    lines = [
        f"/* {header}: the interface table of {interface.name}, generated by",
        "   twodof.fmu.native_builder from the component's twodof.models.interface.Interface.",
        "   Do not edit and do not commit: it is written anew by every build. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#include <math.h> /* INFINITY (a constant: nothing of libm is linked) */",
        "#include <stddef.h>",
        "",
        '#include "twodof_component.h"',
        "",
        f"#define TWODOF_MODEL_IDENTIFIER {_c_string(interface.name)}",
        f"#define TWODOF_GUID {_c_string(guid)}",
        "",
        "/* value references: the positions in Interface.variables() */",
    ]
    for var, macro in zip(variables, macros, strict=True):
        unit = f" [{var.spec.unit}]" if var.spec.unit else ""
        lines.append(f"#define VR_{macro} {var.vr} /* {var.causality} {var.type}{unit}: "
                     f"{_comment(var.spec.description)} */")
    lines.append(f"#define TWODOF_N_VARIABLES {len(variables)}")
    if defines:
        lines += ["", "/* what this component's C file needs besides the table */"]
        lines += [f"#define {key} {value}" for key, value in defines.items()]
    lines += ["",
              "/* inputs: index into the applied-input array u of step() */"]
    for i, spec in enumerate(interface.inputs):
        lines.append(f"#define IN_{_identifier(spec.name)} {i}")
    lines += [f"#define TWODOF_N_INPUTS {len(interface.inputs)}", "",
              "static const TwodofVariable twodof_variables[TWODOF_N_VARIABLES] = {",
              "    /* name, type, causality, start, minimum, maximum, allow_infinite, tunable, "
              "range */"]
    lines += [_variable_row(v) for v in variables]
    lines.append("};")
    def ref(name: str | None) -> str:
        return f"VR_{_identifier(name)}" if name else "-1"

    inputs = [
        f"    {{{_c_string(i.name)}, {ref(i.name)}, {ref(i.limits[0] if i.limits else None)}, "
        f"{ref(i.limits[1] if i.limits else None)}, {ref(i.applied)}}},"
        for i in interface.inputs
    ]
    quantizers = [
        f"    {{{_c_string(o.name)}, {ref(o.name)}, {ref(o.exact or o.name + '_exact')}, "
        f"{ref(o.resolution)}, {int(o.per_revolution)}}},"
        for o in interface.outputs if o.resolution
    ]
    lines += _table("TwodofInput", "twodof_inputs",
                    "name, vr, lower limit vr, upper limit vr, applied vr (-1: none)", inputs)
    lines += _table("TwodofQuantizer", "twodof_quantizers",
                    "name, output vr, exact vr, resolution vr, per revolution", quantizers)
    lines += [
        "",
        "/* the component's retune hook, if its file names one before including this header */",
        "#ifndef TWODOF_RETUNE",
        "#define TWODOF_RETUNE NULL",
        "#endif",
        "",
        "static const TwodofInterface twodof_interface = {",
        "    TWODOF_MODEL_IDENTIFIER, TWODOF_GUID,",
        "    TWODOF_N_VARIABLES, twodof_variables,",
        f"    TWODOF_N_INPUTS, {'twodof_inputs' if inputs else 'NULL'},",
        f"    {len(quantizers)}, {'twodof_quantizers' if quantizers else 'NULL'},",
        "    TWODOF_RETUNE",
        "};",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


def fmi3_variables_header(interface: Interface) -> str:
    """Write the FMI 3.0 layout header of a component (``twodof_fmi3_variables.h``).

    Parameters
    ----------
    interface : Interface
        The component's table.

    Returns
    -------
    str
        Per FMI 2.0 value reference (the index of ``twodof_interface.variables``): the number
        of values of the FMI 3.0 variable there (1 for a scalar, n for an array that starts
        there, 0 for the other elements of an array) and its FMI 3.0 name; and the value
        reference and name of the independent variable time
        (:func:`~twodof.models.interface.fmi3_variables`,
        :func:`~twodof.models.interface.fmi3_time_variable`).
    """
    n = len(interface.variables())
    sizes = [0] * n
    names = ["NULL"] * n
    for var in fmi3_variables(interface):
        sizes[var.vr] = var.size
        names[var.vr] = _c_string(var.name)
    time_name, time_vr = fmi3_time_variable(interface)
    guard = _identifier(FMI3_LAYOUT_HEADER).upper()
    rows = [f"    {{{size}, {name}}}," for size, name in zip(sizes, names, strict=True)]
    lines = [
        f"/* {FMI3_LAYOUT_HEADER}: the FMI 3.0 variables of {interface.name}, generated by",
        "   twodof.fmu.native_builder from twodof.models.interface.fmi3_variables.",
        "   Do not edit and do not commit: it is written anew by every build. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#include <stddef.h>",
        "",
        f"#define TWODOF_FMI3_N_VRS {n} /* the FMI 2.0 value references 0 to {n - 1} */",
        f"#define TWODOF_FMI3_TIME_VR {time_vr} /* the independent variable */",
        f"#define TWODOF_FMI3_TIME_NAME {_c_string(time_name)}",
        "",
        "/* per FMI 2.0 value reference: values of the FMI 3.0 variable there (0: inside an",
        "   array) and its FMI 3.0 name */",
        "static const struct {",
        "    unsigned size;",
        "    const char *name;",
        "} twodof_fmi3_layout[TWODOF_FMI3_N_VRS] = {",
        *rows,
        "};",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


def _table(ctype: str, name: str, columns: str, rows: list[str]) -> list[str]:
    """Write a static C array, or nothing when empty (C99 has no empty arrays)."""
    if not rows:
        return []
    return ["", f"static const {ctype} {name}[{len(rows)}] = {{", f"    /* {columns} */", *rows,
            "};"]


# -- sources and identity ----------------------------------------------------------------------


def _header_name(name: str) -> str:
    return snake_name(name) + "_interface.h"


def _fmi_headers(fmi_version: int) -> dict[str, bytes]:
    """Read the FMI headers of a version that fmpy ships in its ``c-code`` folder."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise NativeBuildError(f"fmpy is not installed: its c-code/ holds the FMI "
                               f"{fmi_version}.0 headers")
    code = Path(next(iter(spec.submodule_search_locations))) / "c-code"
    try:
        return {header: (code / header).read_bytes() for header in _FMI_HEADERS[fmi_version]}
    except OSError as exc:
        raise NativeBuildError(f"FMI {fmi_version}.0 headers not found in {code}: "
                               f"{exc}") from None


def _check_version(fmi_version: int) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version = {fmi_version!r}: a native FMU is FMI 2 or 3")


def native_sources(name: str, guid: str = _GUID_PLACEHOLDER,
                   interface: Interface | None = None, fmi_version: int = 2, *,
                   source: Path | None = None,
                   defines: Mapping[str, str] | None = None) -> dict[str, bytes]:
    """Return the files of ``sources/`` of the native FMU ``name``, by file name.

    Parameters
    ----------
    name : str
        A key of :func:`native_components`.
    guid : str
        GUID written into the generated header (empty: the placeholder hashed for the GUID).
    interface : Interface, optional
        The component's table under another identifier and start values
        (:meth:`Interface.with_starts`); default its own.
    fmi_version : int
        2 or 3: which FMI layer and headers. FMI 3.0 adds the generated layout header
        :data:`FMI3_LAYOUT_HEADER` and ``buildDescription.xml``; its ``guid`` is the FMI 2.0
        FMU's GUID (the instantiationToken).
    source : Path, optional
        The C file of the equations, in place of the component's (an exported system's
        ``lti_system.c``, for any ``interface``); its header is ``<stem>_interface.h``.
    defines : mapping of str to str, optional
        Extra ``#define`` lines of the generated header (:func:`interface_header`).

    Returns
    -------
    dict of str to bytes
        One flat folder: the FMI layer, the numerics, the component file, its generated
        header(s) and the FMI headers (every include resolves in that one folder).

    Raises
    ------
    ValueError
        If ``fmi_version`` is neither 2 nor 3.
    """
    _check_version(fmi_version)
    table = interface or native_interface(name)
    files = {Path(rel).name: (NATIVE_DIR / rel).read_bytes()
             for rel in (*_LAYER_FILES, *_VERSION_FILES[fmi_version])}
    # under NATIVE_DIR, or in a registered component's folder
    own = component(name).native if source is None else source
    if own is None:
        raise NativeBuildError(f"{name} has no C file ({component(name).origin}): write its "
                               f"equations in C beside the model file to build a native FMU")
    files[own.name] = own.read_bytes()
    files.update(_fmi_headers(fmi_version))
    header = _header_name(name) if source is None else f"{source.stem}_interface.h"
    files[header] = interface_header(table, header, guid, defines).encode()
    if fmi_version == 3:
        files[FMI3_LAYOUT_HEADER] = fmi3_variables_header(table).encode()
        c_files = sorted(f for f in files if f.endswith(".c"))
        files["buildDescription.xml"] = _pretty(fmi3_build_description(table, c_files))
    return files


def _pretty(root: Element) -> bytes:
    """Format an XML tree as pythonfmu formats its modelDescription.xml."""
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def _description_xml(name: str, sources: Sequence[str], guid: str,
                     interface: Interface | None = None, fmi_version: int = 2) -> bytes:
    """``modelDescription.xml`` of the native FMU, formatted as pythonfmu formats it."""
    table = interface or native_interface(name)
    tool = f"twodof {__version__} (native C99)"
    if fmi_version == 3:
        return _pretty(fmi3_model_description(table, generation_tool=tool,
                                              instantiation_token=guid))
    root = model_description(table, generation_tool=tool,
                             source_files=sorted(s for s in sources if s.endswith(".c")))
    return _GUID_RE.sub(f'guid="{guid}"'.encode(), _pretty(root), count=1)


def sources_digest(name: str, interface: Interface | None = None, fmi_version: int = 2, *,
                   source: Path | None = None, defines: Mapping[str, str] | None = None) -> str:
    """SHA-256 over everything the native FMU ``name`` is built from (not the binaries).

    FMI 2.0: the sources with the GUID placeholder in the generated header, and the model
    description without GUID: the interface, the C code and the twodof version. The GUID is
    a UUID-5 of it; the build record keeps it, so a staleness check needs no compiler.
    FMI 3.0: the FMI 3.0 sources and model description with that GUID (the FMI 2.0 one, the
    instantiationToken) in them, so the digest changes with either layer. ``source`` and
    ``defines`` as for :func:`native_sources`.

    Raises
    ------
    ValueError
        If ``fmi_version`` is neither 2 nor 3.
    """
    _check_version(fmi_version)
    guid = (_GUID_PLACEHOLDER if fmi_version == 2
            else fmi2_guid(name, interface, source=source, defines=defines))
    sources = native_sources(name, guid, interface, fmi_version, source=source, defines=defines)
    entries = {f"sources/{n}": data for n, data in sources.items()}
    entries["modelDescription.xml"] = _description_xml(name, list(sources), guid, interface,
                                                       fmi_version)
    digest = hashlib.sha256()
    for entry in sorted(entries):
        digest.update(entry.encode() + b"\0" + hashlib.sha256(entries[entry]).digest())
    return digest.hexdigest()


def _guid(digest: str) -> str:
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "twodof-native:" + digest)) + "}"


def fmi2_guid(name: str, interface: Interface | None = None, *, source: Path | None = None,
              defines: Mapping[str, str] | None = None) -> str:
    """Return the GUID of the FMI 2.0 native FMU ``name``: its FMI 3.0 twin's instantiationToken.

    Parameters
    ----------
    name : str
        A key of :func:`native_components`.
    interface : Interface, optional
        The table it is built under (as for :func:`build_native_fmu`).
    source, defines : optional
        As for :func:`native_sources`.

    Returns
    -------
    str
        ``{uuid}``, a UUID-5 of :func:`sources_digest` (FMI 2.0).
    """
    return _guid(sources_digest(name, interface, source=source, defines=defines))


# -- compiling ---------------------------------------------------------------------------------


def _first_error_line(text: str) -> str:
    """Return the compiler's first error line (``error:``), else its first line of output."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for marker in ("error:", "error"):
        for line in lines:
            if marker in line.lower():
                return line
    return lines[0] if lines else "no output"


def compiler_installed() -> bool:
    """Whether native FMUs can be compiled here: the build extra's ``ziglang`` is installed."""
    return importlib.util.find_spec("ziglang") is not None


def zig_version() -> str:
    """Return the version of the ``ziglang`` toolchain (``python -m ziglang version``)."""
    if not compiler_installed():
        raise NativeBuildError(BUILD_EXTRA_MISSING)
    proc = subprocess.run([sys.executable, "-m", "ziglang", "version"], capture_output=True,
                          text=True, check=False)
    if proc.returncode != 0:
        raise NativeBuildError(f"python -m ziglang version failed: "
                               f"{_first_error_line(proc.stderr + proc.stdout)}")
    return proc.stdout.strip()


def _target_flags(target: str, library: str) -> list[str]:
    if "windows" in target:
        return []  # a PE DLL is position independent; zig writes no timestamp into it
    flags = ["-fPIC"]
    if "macos" in target:
        flags.append(f"-Wl,-install_name,@rpath/{library}")  # not the build path
    return flags


def _compile(name: str, target: str, src: Path, work: Path) -> bytes:
    """Compile the sources in ``src`` for one zig target; return the library's bytes."""
    folder, suffix = TARGETS[target]  # a scratch folder: the FMU's folder names come later
    out = work / folder
    out.mkdir()
    library = name + suffix
    # relative paths only, and no debug information: nothing of this machine in the binary
    rel = Path("..") / src.name
    c_files = sorted(p.name for p in src.iterdir() if p.suffix == ".c")
    command = [sys.executable, "-m", "ziglang", "cc", "-target", target, *_CFLAGS,
               *_target_flags(target, library), "-I", str(rel),
               *[str(rel / f) for f in c_files], "-o", library]
    proc = subprocess.run(command, cwd=out, capture_output=True, text=True, check=False)
    if proc.returncode != 0 or not (out / library).is_file():
        raise NativeBuildError(f"{name}: zig cc for {target} failed: "
                               f"{_first_error_line(proc.stderr + proc.stdout)}")
    return (out / library).read_bytes()


def build_native_fmu(name: str, dest_dir: Path | str,
                     targets: Sequence[str] = DEFAULT_TARGETS,
                     interface: Interface | None = None, fmi_version: int = 2, *,
                     source: Path | None = None,
                     defines: Mapping[str, str] | None = None) -> Path:
    """Build the native FMU of the component ``name`` into ``dest_dir``.

    Parameters
    ----------
    name : str
        A key of :func:`native_components` (the model identifier), built in or registered.
    dest_dir : Path or str
        Output directory, created if needed; the FMU is written as ``<name>.fmu``.
    targets : sequence of str
        zig targets to compile, keys of :data:`TARGETS` (default: this machine's platform,
        :data:`DEFAULT_TARGETS`; :func:`targets_of` reads ``--platforms``).
    interface : Interface, optional
        Build the component's code under this table instead (another model identifier
        and start values, :meth:`Interface.with_starts`): a tuned controller.
    fmi_version : int
        2 (default) or 3. An FMI 3.0 FMU has the FMI 3.0 layer, the modelDescription of
        :func:`twodof.fmu.model_description3.fmi3_model_description` with the FMI 2.0 GUID
        as instantiationToken (:func:`fmi2_guid`), ``sources/buildDescription.xml``, and its
        binaries under FMI 3.0's folder names (:data:`FMI3_TARGETS`); its build record
        says ``"fmi_version": 3`` and its ``sources_sha256`` is
        ``sources_digest(name, interface, 3)``.
    source, defines : optional
        Another C file for the equations and extra ``#define`` lines of its header
        (:func:`native_sources`): an exported system (:mod:`twodof.fmu.lti_fmu`), whose
        ``interface`` is its own and ``name`` only names it.

    Returns
    -------
    Path
        The written FMU: ``modelDescription.xml``, ``binaries/<platform>/<id>.<ext>``,
        ``sources/`` and the build record ``resources/twodof_fmu.json``.

    Raises
    ------
    ValueError
        If ``fmi_version`` is neither 2 nor 3.
    KeyError
        If ``name`` has no native component or a target is unknown.
    NativeBuildError
        If the toolchain is missing or a compile fails (names the target and the first
        error line of the compiler).
    """
    _check_version(fmi_version)
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        raise KeyError(f"unknown targets {unknown} (known: {', '.join(TARGETS)})")
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    identifier = interface.name if interface is not None else name
    guid = fmi2_guid(name, interface, source=source, defines=defines)
    digest = sources_digest(name, interface, fmi_version, source=source, defines=defines)
    sources = native_sources(name, guid, interface, fmi_version, source=source, defines=defines)
    compiler = zig_version()
    entries = {f"sources/{n}": data for n, data in sources.items()}
    entries["modelDescription.xml"] = _description_xml(name, list(sources), guid, interface,
                                                       fmi_version)
    folders = _BINARY_FOLDERS[fmi_version]
    with tempfile.TemporaryDirectory(prefix="twodof_native_") as tmp:
        src = Path(tmp) / "src"
        src.mkdir()
        for file, data in sources.items():
            (src / file).write_bytes(data)
        # one zig process per target, side by side: each is a separate compiler run
        with ThreadPoolExecutor(max_workers=max(1, min(len(targets), os.cpu_count() or 1))) as pool:
            libraries = list(pool.map(lambda t: _compile(identifier, t, src, Path(tmp)),
                                      targets))
        for target, library in zip(targets, libraries, strict=True):
            folder, suffix = folders[target]
            entries[f"binaries/{folder}/{identifier}{suffix}"] = library
    record: dict[str, object] = {
        "model": identifier, "twodof_version": __version__, "backend": "native",
        "sources_sha256": digest, "guid": guid, "compiler": f"zig {compiler}",
        "targets": {folders[t][0]: t for t in targets}}
    if fmi_version != 2:  # the FMI 2.0 record stays as it was
        record["fmi_version"] = fmi_version
    if interface is not None:  # a tuned variant: which component's code it runs
        record["component"] = name if source is None else source.stem
    entries[BUILD_INFO_ENTRY] = (json.dumps(record, indent=2, sort_keys=True) + "\n").encode()
    dest = dest_dir / f"{identifier}.fmu"
    write_fmu_archive(entries, dest)
    return dest
