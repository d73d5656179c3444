"""Tiny C co-simulation FMUs built twice, as FMI 2.0 and as FMI 3.0, from one model source.

The master's FMI 3.0 support is tested against these before the project's own FMI 3.0 FMUs
exist: a plant ``tplant`` and a PI controller ``tctrl``. Each model's arithmetic is one C
function (``model_step``) compiled into both wrappers with the same flags, so an FMI 2.0 and
an FMI 3.0 build of one model compute the same numbers to the bit, and any difference in a
loop's results is the master's.

``tplant``: ``x' = -a x + c[1] u + c[2] c[3]`` (explicit Euler, 4 substeps per step),
outputs ``y = x`` and ``csum = c[1] + 10 c[2] + 100 c[3]``; ``c`` is one array parameter
of shape (3,) in FMI 3.0 and the scalars ``c[1]``, ``c[2]``, ``c[3]`` in FMI 2.0.
``tctrl``: ``u = Kp e + Ki I`` with ``e = r - y``, then ``I += e h``.
Both have parameters ``fail_at`` (a step from ``t >= fail_at`` returns Error, with a log
message) and, FMI 3.0 only, ``terminate_at`` (a step from ``t >= terminate_at`` sets
``terminateSimulation``).
"""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

#: fmpy's FMI 2.0 and 3.0 headers
HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
_TARGET = "x86_64-linux-gnu.2.17"
_CFLAGS = ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off"]

#: per model: (name, vr, causality, start) of each scalar; ``c[i]`` of the plant is an array
#: in FMI 3.0
VARIABLES = {
    "tplant": [("u", 0, "input", 0.0), ("y", 1, "output", None), ("a", 2, "parameter", 2.0),
               ("c[1]", 3, "parameter", 1.0), ("c[2]", 4, "parameter", 0.5),
               ("c[3]", 5, "parameter", 0.25), ("csum", 6, "output", None),
               ("fail_at", 7, "parameter", 1e300), ("terminate_at", 8, "parameter", 1e300)],
    "tctrl": [("r", 0, "input", 0.0), ("y", 1, "input", 0.0), ("u", 2, "output", None),
              ("Kp", 3, "parameter", 3.0), ("Ki", 4, "parameter", 1.0),
              ("fail_at", 5, "parameter", 1e300), ("terminate_at", 6, "parameter", 1e300)],
}
_TOKEN = "{5f1c1f6e-0000-4000-8000-00000000%04d}"

_MODEL = r"""
#include <stdlib.h>
#include <string.h>
#define NV 9
typedef struct { double v[NV]; double x; double t0; int plant; int failed; } Model;

static void model_reset(Model *m, int plant) {
    memset(m, 0, sizeof *m);
    m->plant = plant;
    START_VALUES
}

static void model_outputs(Model *m) {
    if (m->plant) { m->v[1] = m->x; m->v[6] = m->v[3] + 10.0 * m->v[4] + 100.0 * m->v[5]; }
}

/* 0: ok; 1: failed (fail_at); 2: terminate (terminate_at) */
static int model_step(Model *m, double t, double h) {
    int fail_vr = m->plant ? 7 : 5, term_vr = m->plant ? 8 : 6, i;
    if (t >= m->v[fail_vr]) return 1;
    if (t >= m->v[term_vr]) return 2;
    if (m->plant) {
        double dt = h / 4.0;
        for (i = 0; i < 4; i++)
            m->x = m->x + dt * (-m->v[2] * m->x + m->v[3] * m->v[0] + m->v[4] * m->v[5]);
    } else {
        double e = m->v[0] - m->v[1];
        m->v[2] = m->v[3] * e + m->v[4] * m->x;
        m->x = m->x + e * h;
    }
    model_outputs(m);
    return 0;
}
"""

_FMI2 = r"""
#include "fmi2Functions.h"
typedef struct { Model m; fmi2CallbackFunctions cb; char name[64]; } Inst;
#define EXPORT __attribute__((visibility("default")))

EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }
EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
        fmi2String res, const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    Inst *s; (void)type; (void)res; (void)vis; (void)log;
    if (strcmp(guid, TOKEN) != 0) return NULL;
    s = (Inst *)calloc(1, sizeof(Inst));
    if (!s) return NULL;
    s->cb = *cb;
    strncpy(s->name, name, 63);
    model_reset(&s->m, PLANT);
    return s;
}
EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b,
        fmi2Real t, fmi2Boolean d, fmi2Real e) {
    (void)c; (void)a; (void)b; (void)t; (void)d; (void)e; return fmi2OK; }
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    model_outputs(&((Inst *)c)->m); return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    model_reset(&((Inst *)c)->m, PLANT); return fmi2OK; }
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Real v[]) {
    size_t i; Inst *s = (Inst *)c;
    for (i = 0; i < n; i++) { if (vr[i] >= NV) return fmi2Error; s->m.v[vr[i]] = v[i]; }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        fmi2Real v[]) {
    size_t i; Inst *s = (Inst *)c;
    for (i = 0; i < n; i++) { if (vr[i] >= NV) return fmi2Error; v[i] = s->m.v[vr[i]]; }
    return fmi2OK;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean n) {
    Inst *s = (Inst *)c; int r = model_step(&s->m, t, h); (void)n;
    if (r == 1) {
        s->cb.logger(s->cb.componentEnvironment, s->name, fmi2Error, "logStatusError",
                     "doStep failed on purpose (fail_at)");
        return fmi2Error;
    }
    return fmi2OK;
}
"""

_FMI3 = r"""
#include "fmi3Functions.h"
typedef struct { Model m; fmi3LogMessageCallback log; fmi3InstanceEnvironment env; } Inst;
#define EXPORT __attribute__((visibility("default")))

/* how many values value reference vr holds: the plant's c is an array of 3 */
static size_t size_of(const Inst *s, fmi3ValueReference vr) {
    return s->m.plant && vr == 3 ? 3 : 1;
}
EXPORT const char *fmi3GetVersion(void) { return fmi3Version; }
EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token,
        fmi3String res, fmi3Boolean vis, fmi3Boolean log, fmi3Boolean ev, fmi3Boolean early,
        const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env,
        fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback upd) {
    Inst *s; (void)name; (void)res; (void)vis; (void)log; (void)ev; (void)early; (void)req;
    (void)nreq; (void)upd;
    if (strcmp(token, TOKEN) != 0) return NULL;
    s = (Inst *)calloc(1, sizeof(Inst));
    if (!s) return NULL;
    s->log = logger; s->env = env;
    model_reset(&s->m, PLANT);
    return s;
}
EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }
EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean a, fmi3Float64 b,
        fmi3Float64 t, fmi3Boolean d, fmi3Float64 e) {
    (void)c; (void)a; (void)b; (void)t; (void)d; (void)e; return fmi3OK; }
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    model_outputs(&((Inst *)c)->m); return fmi3OK; }
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    model_reset(&((Inst *)c)->m, PLANT); return fmi3OK; }
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
        const fmi3Float64 v[], size_t nv) {
    size_t i, j, k = 0; Inst *s = (Inst *)c;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi3Error;
        for (j = 0; j < size_of(s, vr[i]); j++) {
            if (k >= nv) return fmi3Error;
            s->m.v[vr[i] + j] = v[k++];
        }
    }
    return k == nv ? fmi3OK : fmi3Error;
}
EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
        fmi3Float64 v[], size_t nv) {
    size_t i, j, k = 0; Inst *s = (Inst *)c;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi3Error;
        for (j = 0; j < size_of(s, vr[i]); j++) {
            if (k >= nv) return fmi3Error;
            v[k++] = s->m.v[vr[i] + j];
        }
    }
    return k == nv ? fmi3OK : fmi3Error;
}
EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean n,
        fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Inst *s = (Inst *)c; int r = model_step(&s->m, t, h); (void)n;
    *event = fmi3False; *early = fmi3False; *terminate = r == 2 ? fmi3True : fmi3False;
    *last = r == 0 ? t + h : t;
    if (r == 1) {
        s->log(s->env, fmi3Error, "logStatusError", "doStep failed on purpose (fail_at)");
        return fmi3Error;
    }
    return fmi3OK;
}
"""

_IMPLEMENTED = {2: set(re.findall(r"EXPORT [^(]*?\b(fmi2\w+)\(", _FMI2)),
                3: set(re.findall(r"EXPORT [^(]*?\b(fmi3\w+)\(", _FMI3))}


def _stubs(version: int) -> str:
    """Every other function of the FMI API, returning Error (NULL for an instantiate)."""
    header = (HEADERS / f"fmi{version}FunctionTypes.h").read_text()
    p = f"fmi{version}"
    out = []
    for ret, name, args in re.findall(
            rf"typedef\s+({p}Status|{p}Instance|{p}Component)\s+({p}\w+)TYPE\s*\((.*?)\);",
            header, re.S):
        if name in _IMPLEMENTED[version]:
            continue
        value = f"{p}Error" if ret.endswith("Status") else "NULL"
        args = re.sub(r"/\*.*?\*/", "", args).strip() or "void"
        out.append(f"EXPORT {ret} {name}({args}) {{ return {value}; }}")
    return "\n".join(out)


def _start_values(model: str) -> str:
    return " ".join(f"m->v[{vr}] = {start!r};" for _, vr, _, start in VARIABLES[model]
                    if start is not None)


def _model_description(model: str, version: int, token: str) -> str:
    variables = VARIABLES[model]
    if version == 2:
        rows, outputs = [], []
        for index, (name, vr, causality, start) in enumerate(variables, 1):
            variability = "fixed" if causality == "parameter" else "continuous"
            start_attr = f' start="{start!r}"' if start is not None else ""
            initial = "" if causality == "output" else ' initial="exact"'
            rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" '
                        f'causality="{causality}" variability="{variability}"{initial}>'
                        f"<Real{start_attr}/></ScalarVariable>")
            if causality == "output":
                outputs.append(f'<Unknown index="{index}" dependencies=""/>')
        return (f'<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
                f'modelName="{model}" guid="{token}" variableNamingConvention="structured">'
                f'<CoSimulation modelIdentifier="{model}" '
                f'canHandleVariableCommunicationStepSize="true"/><ModelVariables>'
                f'{"".join(rows)}</ModelVariables><ModelStructure><Outputs>'
                f'{"".join(outputs)}</Outputs></ModelStructure></fmiModelDescription>')
    rows = ['<Float64 name="time" valueReference="99" causality="independent" '
            'variability="continuous"/>']
    outputs = []
    for name, vr, causality, start in variables:
        if name.startswith("c[") and model == "tplant":
            if name != "c[1]":
                continue
            starts = " ".join(repr(s) for n, _, _, s in variables if n.startswith("c["))
            rows.append(f'<Float64 name="c" valueReference="{vr}" causality="parameter" '
                        f'variability="fixed" start="{starts}"><Dimension start="3"/>'
                        f"</Float64>")
            continue
        variability = "fixed" if causality == "parameter" else "continuous"
        start_attr = f' start="{start!r}"' if start is not None else ""
        rows.append(f'<Float64 name="{name}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}"{start_attr}/>')
        if causality == "output":
            outputs.append(f'<Output valueReference="{vr}"/>')
    return (f'<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="3.0" '
            f'modelName="{model}" instantiationToken="{token}" '
            f'variableNamingConvention="structured"><CoSimulation modelIdentifier="{model}" '
            f'canHandleVariableCommunicationStepSize="true"/><ModelVariables>'
            f'{"".join(rows)}</ModelVariables><ModelStructure>{"".join(outputs)}'
            f"</ModelStructure></fmiModelDescription>")


def build_test_fmu(model: str, version: int, dest_dir: Path) -> Path:
    """Compile ``model`` (``tplant`` or ``tctrl``) as an FMI ``version`` FMU for linux64.

    Parameters
    ----------
    model : {"tplant", "tctrl"}
        Which model.
    version : {2, 3}
        The FMI version of the wrapper.
    dest_dir : Path
        Where ``<model>_fmi<version>.fmu`` goes (created if missing).

    Returns
    -------
    Path
        The FMU file.

    Raises
    ------
    RuntimeError
        If compiling fails (the compiler's first error line).
    """
    dest_dir = Path(dest_dir)
    work = dest_dir / f"build_{model}_fmi{version}"
    work.mkdir(parents=True, exist_ok=True)
    token = _TOKEN % (version * 10 + (model == "tplant"))
    wrapper = _FMI2 if version == 2 else _FMI3
    source = (_MODEL.replace("START_VALUES", _start_values(model))
              + f'#define TOKEN "{token}"\n#define PLANT {int(model == "tplant")}\n'
              + wrapper + _stubs(version) + "\n")
    c_file = work / f"{model}.c"
    c_file.write_text(source)
    library = work / f"{model}.so"
    command = [sys.executable, "-m", "ziglang", "cc", "-target", _TARGET, *_CFLAGS,
               "-I", str(HEADERS), str(c_file), "-o", str(library)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        lines = (result.stderr + result.stdout).splitlines()
        first = next((line for line in lines if "error" in line.lower()),
                     lines[0] if lines else f"exit status {result.returncode}")
        raise RuntimeError(f"compiling {model} (FMI {version}) failed: {first.strip()}")
    platform = "linux64" if version == 2 else "x86_64-linux"
    fmu = dest_dir / f"{model}_fmi{version}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", _model_description(model, version, token))
        archive.write(library, f"binaries/{platform}/{model}.so")
    return fmu
