"""The disk cache of designs: computed once per machine, never read when anything changed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from twodof.design import cache
from twodof.design import named_designs as registry
from twodof.studies import catalog


@pytest.fixture
def own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Give a fresh design cache, and a registry whose in-process memory is empty."""
    directory = tmp_path / "designs"
    monkeypatch.setenv(cache.CACHE_ENV, str(directory))
    registry._cached_design.cache_clear()
    yield directory
    registry._cached_design.cache_clear()


@pytest.fixture
def counting(monkeypatch: pytest.MonkeyPatch) -> list[dict]:
    """Register a design ``counting`` that records each time it is computed."""
    calls: list[dict] = []

    def design(gain: float = 1.0, taps: int = 3) -> dict[str, float]:
        calls.append({"gain": gain, "taps": taps})
        return {"K": gain * 0.1, "n": taps, "tiny": 5e-324, "third": 1 / 3}

    monkeypatch.setitem(registry.DESIGNS, "counting", design)
    return calls


def test_a_design_is_computed_once_then_read_back_exactly(own_cache: Path,
                                                          counting: list[dict]) -> None:
    first = catalog.apply_design("counting", {"gain": 2.5})
    registry._cached_design.cache_clear()  # a new process: only the disk remembers
    second = catalog.apply_design("counting", {"gain": 2.5})
    assert len(counting) == 1
    assert second == first
    assert [type(v) for v in second.values()] == [type(v) for v in first.values()]
    assert second["tiny"] == 5e-324 and second["third"] == 1 / 3  # every digit kept
    assert cache.info().files == cache.info().current == 1
    catalog.apply_design("counting", {"gain": 2.0})  # other options: another entry
    assert len(counting) == 2 and cache.info().files == 2


def test_other_code_or_a_damaged_file_is_never_read(own_cache: Path, counting: list[dict],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    catalog.apply_design("counting", {})
    (entry,) = own_cache.glob("counting-*.json")
    entry.write_text(entry.read_text()[:-10])  # torn
    registry._cached_design.cache_clear()
    catalog.apply_design("counting", {})
    assert len(counting) == 2  # recomputed, and rewritten whole
    assert dict(json.loads(entry.read_text())["values"])["n"] == 3
    monkeypatch.setattr(cache, "code_digest", lambda source=None: "edited design code")
    registry._cached_design.cache_clear()
    catalog.apply_design("counting", {})
    assert len(counting) == 3
    assert cache.info().current == 1 and cache.info().files == 2


def test_the_digest_covers_the_design_and_model_code_and_the_designs_folder() -> None:
    digest = cache.code_digest()
    assert len(digest) == 64
    package = Path(cache.__file__).resolve().parent.parent
    assert (package / "models" / "preview.py").is_file()
    # a study's design is keyed by its folder's code too (the arm's K2 synthesis)
    arm = package / "studies" / "arm"
    assert (arm / "k2_synthesis.py").is_file()
    assert cache.code_digest(arm) not in (digest, cache.code_digest(package / "studies" / "qube"))


def test_off_keeps_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           counting: list[dict]) -> None:
    monkeypatch.setenv(cache.CACHE_ENV, "off")
    monkeypatch.setattr(cache, "cache_dir", lambda: tmp_path / "never")
    registry._cached_design.cache_clear()
    catalog.apply_design("counting", {})
    registry._cached_design.cache_clear()
    catalog.apply_design("counting", {})
    assert len(counting) == 2 and not (tmp_path / "never").exists()


def test_a_second_process_resolves_arm_fig5_without_synthesis(fmu_dir: Path,
                                                              tmp_path: Path) -> None:
    env = {**os.environ, cache.CACHE_ENV: str(tmp_path / "designs"),
           "TWODOF_FMU_DIR": str(fmu_dir)}
    load = ("import twodof\nfrom twodof.scenario.resolve import resolve_scenario\n"
            "resolve_scenario(twodof.load('arm_fig5'))")
    first = subprocess.run([sys.executable, "-c", load], env=env, capture_output=True,
                           text=True, check=False)
    assert first.returncode == 0, first.stderr
    # the second process cannot synthesize: resolving must not need it (the disk cache)
    forbid = ("import twodof.studies.arm.k2_synthesis as k\n"
              "def refuse(*a, **k2): raise SystemExit('synthesis was called')\n"
              "k.synthesized_k2 = refuse\n" + load)
    second = subprocess.run([sys.executable, "-c", forbid], env=env, capture_output=True,
                            text=True, check=False)
    assert second.returncode == 0, second.stderr
    shown = subprocess.run([sys.executable, "-m", "twodof", "cache", "info"], env=env,
                           capture_output=True, text=True, check=True).stdout
    assert str(tmp_path / "designs") in shown and " 0 by other code" in shown
    cleared = subprocess.run([sys.executable, "-m", "twodof", "cache", "clear"], env=env,
                             capture_output=True, text=True, check=True).stdout
    assert "removed" in cleared and not list((tmp_path / "designs").glob("*.json"))


@pytest.mark.fmu
def test_a_loop_analysis_is_computed_once_for_its_inputs(own_cache: Path, fmu_dir: Path,
                                                         monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    import dataclasses

    from twodof.locations import find_scenario
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.runner import run_scenario

    kinds = catalog.analysis_kinds()
    calls: list[str] = []

    def counting(master, case):  # the qube study's analysis, counted
        calls.append(case.name)
        return kinds["qube_loop"].analyse(master, case)

    counted = {**kinds, "qube_loop": dataclasses.replace(kinds["qube_loop"], analyse=counting)}
    monkeypatch.setattr(catalog, "analysis_kinds", lambda: counted)
    scenario = load_scenario(find_scenario("qube_table2"), fmu_dir)
    first = run_scenario(scenario, cases=["pd"], progress=False)
    second = run_scenario(scenario, cases=["pd"], progress=False)
    assert calls == ["pd"]  # the second run read the analysis back
    assert second.metric_values == first.metric_values
    assert second.analyses["pd"].keys() == first.analyses["pd"].keys()
    assert len(list(own_cache.glob("analysis.qube_loop-*.pickle"))) == 1
    # other inputs (a parameter the analysis reads): computed again, kept beside
    heavier = scenario.with_overrides({"plant.m_d": 0.06})  # the disc: 0.053 kg nominal
    third = run_scenario(heavier, cases=["pd"], progress=False)
    assert calls == ["pd", "pd"]
    assert third.metric_values["pd.gain_margin"] != first.metric_values["pd.gain_margin"] or \
        third.metric_values["pd.phase_margin_deg"] != first.metric_values["pd.phase_margin_deg"]
    assert len(list(own_cache.glob("analysis.qube_loop-*.pickle"))) == 2


def test_a_design_read_back_keeps_the_order_of_its_values(own_cache: Path,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    # the order is the design's (an exported SSD lists the parameters in it), not sorted
    monkeypatch.setitem(registry.DESIGNS, "ordered",
                        lambda: {"zeta": 1.0, "alpha": 2.0, "K.num[10]": 3.0, "K.num[2]": 4.0})
    first = catalog.apply_design("ordered", {})
    registry._cached_design.cache_clear()
    second = catalog.apply_design("ordered", {})
    assert list(second) == list(first) == ["zeta", "alpha", "K.num[10]", "K.num[2]"]
