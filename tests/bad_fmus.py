"""Broken FMU files for the bad-input corpus, one per way an FMU file can be unusable.

``not_a_zip``, ``no_model_description``, ``zip_slip`` (an entry escaping the extraction
directory), ``fmi1``, ``fmi3``, ``me_only`` (Model Exchange only), ``feedthrough`` (the
fault injector declaring ``y`` dependent on ``u``), ``loop_a``/``loop_b`` (a symbolic link
loop) and ``directory.fmu`` (a directory).
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

from slave_helpers import write_model_exchange_only


def make_bad_fmus(bad: Path, fmu_dir: Path, thirdparty: Path) -> Path:
    """Write into ``bad`` one broken FMU file per way an FMU file can be unusable."""
    (bad / "not_a_zip.fmu").write_text("this is not an FMU\n")
    with zipfile.ZipFile(bad / "no_model_description.fmu", "w") as zf:
        zf.writestr("binaries/linux64/x.so", b"")
    shutil.copy(fmu_dir / "QubeServo2.fmu", bad / "zip_slip.fmu")
    with zipfile.ZipFile(bad / "zip_slip.fmu", "a") as zf:
        zf.writestr("../escaped.txt", b"outside")
    with zipfile.ZipFile(bad / "fmi1.fmu", "w") as zf:
        zf.writestr("modelDescription.xml",
                    '<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" '
                    'modelName="m" modelIdentifier="m" guid="{00000000-0000-0000-0000-'
                    '000000000000}" numberOfContinuousStates="0" '
                    'numberOfEventIndicators="0"><ModelVariables/></fmiModelDescription>')
    shutil.copy(thirdparty / "FMU3Model.fmu", bad / "fmi3.fmu")
    write_model_exchange_only(thirdparty / "Mass_Damper.fmu", bad / "me_only.fmu")
    _declare_feedthrough(fmu_dir / "native" / "FaultInjector.fmu", bad / "feedthrough.fmu")
    (bad / "loop_a.fmu").symlink_to(bad / "loop_b.fmu")
    (bad / "loop_b.fmu").symlink_to(bad / "loop_a.fmu")
    (bad / "directory.fmu").mkdir()
    return bad


def _declare_feedthrough(source: Path, target: Path) -> None:
    """Copy the fault injector, declaring its output ``y`` directly dependent on ``u``.

    (It is a pass-through, so the declaration is true of its equations; ours declare no
    feedthrough because the injector holds ``y`` over the step.)
    """
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                names = re.findall(r'<ScalarVariable name="([^"]+)"', text)
                u = names.index("u") + 1
                text, n = re.subn(r'(<Outputs>\s*<Unknown index="\d+") dependencies=""',
                                  rf'\1 dependencies="{u}"', text)
                assert n == 1
                data = text.encode()
            dst.writestr(item, data)
