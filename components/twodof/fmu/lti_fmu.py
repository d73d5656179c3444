"""The two FMUs of an exported LTI system: one configuration, both backends.

An exported system (``twodof export``, :mod:`twodof.app.export`) is a configuration of the
one model :class:`twodof.models.lti_controller.LTIController`: its matrices, names, units,
limits and anti-windup (:func:`twodof.models.lti_controller.check_config`). Its interface
table is :func:`~twodof.models.lti_controller.lti_interface` of it, and

* its pythonfmu FMU runs a script written here: a :class:`~twodof.fmu.slave.TwodofSlave`
  named as the system whose table and model come from the configuration, embedded in the
  script as JSON (built as every pythonfmu FMU, :func:`twodof.fmu.builder._build_script`;
  for FMI 3.0 the same script on :class:`~twodof.fmu.slave3.TwodofSlave3`);
* its native FMU is the shared FMI layer with ``twodof/native/lti_system.c``, whose
  dimensions and value references are ``#define`` lines of the generated header
  (:func:`lti_defines`).

Both backends run the same loops in the same order, so they give the same bits.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from twodof.models.components import snake_name
from twodof.models.interface import Interface
from twodof.models.lti_controller import lti_interface, matrix_names

from .builder import _build_script, fmu_file

__all__ = ["LTI_SOURCE", "build_lti_fmu", "lti_defines", "lti_script"]

#: The C file of every exported system's equations.
LTI_SOURCE = Path(__file__).resolve().parent.parent / "native" / "lti_system.c"

_AW_CODES = {"none": 0, "back-calculation": 1, "conditional": 2}


def lti_defines(table: Interface, config: Mapping[str, Any]) -> dict[str, str]:
    """Return the ``#define`` lines ``lti_system.c`` needs, from the table and configuration.

    ``LTI_NX``, ``LTI_NU``, ``LTI_NY``; ``LTI_AW`` (0 none, 1 back-calculation, 2
    conditional); ``LTI_HOLD`` (an initializer of the held-state flags); the first value
    reference of each block: ``LTI_VR_T``, ``LTI_VR_A``, ``LTI_VR_B``, ``LTI_VR_C``,
    ``LTI_VR_D``, ``LTI_VR_X0``, ``LTI_VR_L``, ``LTI_VR_SIGNALS`` (the first input's
    ``_min``), ``LTI_VR_Y`` (the first output), ``LTI_VR_X`` (the local ``x[1]``); 0 for
    a block the system has not (never read then).
    """
    n, m, p = len(config["x0"]), len(config["inputs"]), len(config["outputs"])

    def vr(name: str | None) -> str:
        return "0" if name is None else str(table.variable(name).vr)

    def first(prefix: str, rows: int, columns: int | None = None) -> str:
        names = matrix_names(prefix, rows, columns)
        return vr(names[0] if names else None)

    hold = config.get("hold") if config["anti_windup"] == "conditional" else None
    flags = [int(h) for h in hold] if hold else [0] * n
    return {
        "LTI_NX": str(n), "LTI_NU": str(m), "LTI_NY": str(p),
        "LTI_AW": str(_AW_CODES[config["anti_windup"]]),
        "LTI_HOLD": "{" + ", ".join(str(f) for f in flags or [0]) + "}",
        "LTI_VR_T": vr("T"),
        "LTI_VR_A": first("A", n, n), "LTI_VR_B": first("B", n, m),
        "LTI_VR_C": first("C", p, n), "LTI_VR_D": first("D", p, m),
        "LTI_VR_X0": first("x0", n),
        "LTI_VR_L": first("L", n, p) if config["anti_windup"] == "back-calculation" else "0",
        "LTI_VR_SIGNALS": vr(f"{config['inputs'][0]['name']}_min"),
        "LTI_VR_Y": vr(config["outputs"][0]["name"]),
        "LTI_VR_X": first("x", n),
    }


def lti_script(config: Mapping[str, Any]) -> str:
    """Return the pythonfmu script of the system ``config``: its slave, the configuration in it.

    The slave's hooks are the model's: ``create_model`` builds an
    :class:`~twodof.models.lti_controller.LTIController` from the configuration and the
    checked parameters, ``advance`` steps it with the inputs in table order. A step of
    another size than the period is the model's ``ValueError``: the slave refuses it
    (fmi2Discard under pythonfmu, the model rolled back; :mod:`twodof.fmu.slave`).
    """
    name = config["name"]
    text = json.dumps(config, sort_keys=True)
    return (f'"""pythonfmu FMU of {name}, an LTI system exported by twodof export."""\n\n'
            "from __future__ import annotations\n\n"
            "import json\n\n"
            "from twodof.fmu.slave import TwodofSlave\n"
            "from twodof.models import lti_controller\n\n"
            f"CONFIG = json.loads({text!r})\n\n\n"
            f"class {name}(TwodofSlave):\n"
            f'    """{name}: twodof.models.lti_controller.LTIController of CONFIG."""\n\n'
            "    table = lti_controller.lti_interface(CONFIG)\n\n"
            "    def create_model(self, p):\n"
            '        """Build the sampled system from the checked parameters."""\n'
            "        return lti_controller.LTIController(CONFIG, p)\n\n"
            "    def initial_values(self):\n"
            '        """The outputs at x0 and the inputs\' start values, and x0."""\n'
            "        return self.model.values()\n\n"
            "    def advance(self, t, h, u):\n"
            '        """One sample: the inputs at t, the output held over [t, t + h)."""\n'
            "        self.model.step([u[spec.name] for spec in self.inputs], h)\n"
            "        return self.model.values()\n")


def build_lti_fmu(config: Mapping[str, Any], dest_dir: Path | str, backend: str = "python",
                  targets: Sequence[str] | None = None, fmi: int = 2) -> Path:
    """Build one FMU of the exported system ``config``.

    Parameters
    ----------
    config : mapping
        The configuration (:func:`twodof.models.lti_controller.check_config`; JSON-able).
    dest_dir : Path or str
        FMU directory: the FMU is :func:`twodof.fmu.builder.fmu_file` of it
        (``<dest_dir>/<name>.fmu``, ``<dest_dir>/native/<name>.fmu``, the FMI 3.0 ones under
        ``<dest_dir>/fmi3/``).
    backend : {"python", "native"}
        Which implementation.
    targets : sequence of str, optional
        zig targets of the native FMU (default: this machine's platform).
    fmi : {2, 3}
        FMI version. An FMI 3.0 FMU's instantiationToken is the GUID of its FMI 2.0 twin.

    Returns
    -------
    Path
        The written FMU.

    Raises
    ------
    ValueError
        A configuration that is not exportable (one line).
    twodof.fmu.native_builder.NativeBuildError
        The compiler is missing or fails.
    """
    table = lti_interface(config)
    dest = fmu_file(table.name, dest_dir, backend, fmi)
    if backend == "python":
        return _build_script(f"twodof_{snake_name(table.name)}.py", lti_script(config),
                             table.name, dest.parent, None, fmi,
                             twin=fmu_file(table.name, dest_dir, "python", 2))
    from .native_builder import DEFAULT_TARGETS, build_native_fmu

    return build_native_fmu(table.name, dest.parent, tuple(targets or DEFAULT_TARGETS),
                            interface=table, source=LTI_SOURCE,
                            defines=lti_defines(table, config), fmi_version=fmi)
