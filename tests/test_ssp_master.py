"""The SSP master (``hha_experiments.ssp_master``) on the native controller and plant FMUs
(C: the same FMUs under every mutant of the master): the loop against the co-simulation
master, the SSD's values and the run's overrides, the hook, and every refusal's words."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element

import numpy as np
import pytest

from hha_ctrl.controllers import make_controller
from hha_experiments.cosim import CosimConfig, run_cosimulation
from hha_experiments.fmu_session import FmuSession
from hha_experiments.results import COLUMNS
from hha_experiments.ssp_master import KIND_NUMBERS, SspRun, run_ssp


@pytest.fixture(scope="module")
def native_ssp(tmp_path_factory, native_controller_fmu_path: Path,
               native_fmu_path: Path) -> Path:  # fmt: skip
    from fmu.ssp import build_ssp

    return build_ssp(tmp_path_factory.mktemp("ssp") / "native.ssp", "hha",
                     fmus=(native_controller_fmu_path, native_fmu_path))  # fmt: skip


@pytest.mark.parametrize("name", ["smc-eso", "fsmc-eso"])
def test_the_loop_is_the_co_simulation_masters(native_ssp: Path, native_fmu_path: Path,
                                               name: str) -> None:  # fmt: skip
    seen: list[tuple[int, float]] = []
    result = run_ssp(native_ssp, SspRun(controller=name, t_end=0.05),
                     lambda n, t: seen.append((n, t)))  # fmt: skip
    assert result.completed and result.message == "completed" and result.controller == name
    assert seen == [(n, n * 1e-3) for n in range(51)]
    ref = run_cosimulation(native_fmu_path, make_controller(name), CosimConfig(t_end=0.05))
    assert len(result.data) == len(ref.data) == 51 and result.data.dtype.names == COLUMNS
    assert np.array_equal(result.data["time"], ref.data["time"])
    for column in COLUMNS:
        assert np.max(np.abs(result.data[column] - ref.data[column])) <= 1e-12, column
    assert result.config.t_end == 0.05 and result.config.step == 1e-3


def test_the_ssds_values_and_the_runs_overrides(native_ssp: Path, native_fmu_path: Path) -> None:
    from fmpy.ssp.ssd import read_ssd

    from hha_experiments.ssp_master import ssd_parameters

    values = ssd_parameters(read_ssd(str(native_ssp)))
    assert values["controller.kind"] == str(KIND_NUMBERS["fsmc-eso"])
    assert values["plant.q1_0"] == "0.22"
    result = run_ssp(native_ssp, SspRun(t_end=0.02, step=2e-3,
                                         parameters={"plant.q2_0": 0.18}))  # fmt: skip
    assert result.controller == "fsmc-eso" and result.config.step == 2e-3
    assert len(result.data) == 11 and result.data["q2"][0] == 0.18
    assert result.data["time"][-1] == 0.02
    smc = run_ssp(native_ssp, SspRun(controller="smc", t_end=0.01))
    ref = run_cosimulation(native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.01))
    assert smc.controller == "smc" and np.max(np.abs(smc.data["tau1"] - ref.data["tau1"])) < 1e-12
    assert KIND_NUMBERS == {"smc": 1, "smc-eso": 2, "fsmc-eso": 3}


def test_the_default_span_is_the_ssds_stop_time(native_ssp: Path) -> None:
    result = run_ssp(native_ssp, SspRun(controller="smc"))
    assert result.completed and result.config.t_end == 4.0 and len(result.data) == 4001


def test_a_refused_step_ends_the_run_with_the_fmus_message(native_ssp: Path) -> None:
    result = run_ssp(native_ssp, SspRun(t_end=0.01,
                                        parameters={"controller.surface_gain1": -1.0}))  # fmt: skip
    assert not result.completed and len(result.data) == 0
    assert result.message.startswith("stopped: controller refused the step at t = 0.000000 s (")
    assert "surface_gain1 = -1.0" in result.message and result.message.endswith(")")
    late = run_ssp(native_ssp, SspRun(t_end=0.01, parameters={"plant.mass_scale": -1.0}))
    assert late.message.startswith("stopped: plant refused the step at t = 0.000000 s (")
    assert len(late.data) == 1  # the controller's row at t = 0 was written


@pytest.mark.parametrize(
    ("run", "message"),
    [(SspRun(parameters={"controller.gain": 1.0}), "^component 'controller' has no variable "
      "'gain'$"),
     (SspRun(parameters={"arm.q1_0": 1.0}), r"^parameter 'arm\.q1_0': no component 'arm' in "
      "the SSP$"),
     (SspRun(t_end=0.0105), "positive multiple")],
)  # fmt: skip
def test_bad_overrides_are_refused_by_name(native_ssp: Path, run: SspRun, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        run_ssp(native_ssp, run)


def test_bad_runs_and_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^unknown controller 'pid'; choose one of \('smc', "
                       r"'smc-eso', 'fsmc-eso'\)$"):  # fmt: skip
        SspRun(controller="pid")
    for name in ("t_end", "step"):
        for bad in (0.0, -1.0, math.inf, math.nan, "1"):
            with pytest.raises(ValueError, match=rf"^SspRun\.{name} must be a finite number > 0 "
                               rf"s, got {bad!r}$".replace("(", r"\(")):  # fmt: skip
                SspRun(**{name: bad})
    SspRun(t_end=1, step=1e-3)
    missing = tmp_path / "missing.ssp"
    with pytest.raises(ValueError, match=f"^no SSP file at {missing}$"):
        run_ssp(missing)
    junk = tmp_path / "junk.ssp"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=f"^{junk} is not a valid SSP: "):
        run_ssp(junk)


@pytest.fixture
def extracted(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """The directories that ``fmpy.extract`` makes during the test, in order."""
    import fmpy

    made: list[Path] = []
    extract = fmpy.extract

    def recording(*args, **kwargs):
        made.append(Path(extract(*args, **kwargs)))
        return str(made[-1])

    monkeypatch.setattr(fmpy, "extract", recording)
    return made


def _changed_sessions(monkeypatch: pytest.MonkeyPatch,
                      change: Callable[[FmuSession, str], object]) -> None:  # fmt: skip
    """Every component's FmuSession that the SSP master opens goes through
    ``change(session, instance_name)`` first."""
    from hha_experiments import ssp_master

    session = ssp_master.FmuSession

    def changed(path: Path, **kwargs: Any) -> FmuSession:
        made = session(path, **kwargs)
        change(made, kwargs["instance_name"])
        return made

    monkeypatch.setattr(ssp_master, "FmuSession", changed)


def test_the_extracted_files_are_removed_after_the_run(native_ssp: Path,
                                                       extracted: list[Path]) -> None:  # fmt: skip
    run_ssp(native_ssp, SspRun(t_end=0.002))
    with pytest.raises(ValueError):
        run_ssp(native_ssp, SspRun(parameters={"controller.gain": 1.0}))
    assert len(extracted) >= 2 and not any(p.exists() for p in extracted)


# -- SSDs that fmu/ssp.py does not write: the archive's SSD edited under the test ----------

_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
_SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
#: A change made to an SSD's root element in place.
Edit = Callable[[Element], None]


def _edited(ssp: Path, dest: Path, edit: Edit) -> Path:
    """A copy of the archive ``ssp`` at ``dest`` whose SSD ``edit(root)`` has changed."""
    import xml.etree.ElementTree as ET
    import zipfile

    import fmu.ssp  # noqa: F401  (registers the ssd/ssv/ssc prefixes)

    with zipfile.ZipFile(ssp) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    root = ET.fromstring(entries["SystemStructure.ssd"])
    edit(root)
    entries["SystemStructure.ssd"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(dest, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    return dest


def _system(root: Element) -> Element:
    return root.find(f"{_SSD}System")


def _drop_parameter(name: str) -> Edit:
    def edit(root: Element) -> None:
        params = root.find(f".//{_SSV}Parameters")
        (p,) = [p for p in params if p.get("name") == name]
        params.remove(p)

    return edit


def _binding(prefix: str | None, values: dict[str, float]) -> Element:
    """An ssd:ParameterBindings element with one inline set of Real ``values``."""
    import xml.etree.ElementTree as ET

    bindings = ET.Element(f"{_SSD}ParameterBindings")
    binding = ET.SubElement(bindings, f"{_SSD}ParameterBinding",
                            {} if prefix is None else {"prefix": prefix})  # fmt: skip
    pset = ET.SubElement(ET.SubElement(binding, f"{_SSD}ParameterValues"),
                         f"{_SSV}ParameterSet", version="1.0", name="test")  # fmt: skip
    params = ET.SubElement(pset, f"{_SSV}Parameters")
    for name, value in values.items():
        p = ET.SubElement(params, f"{_SSV}Parameter", name=name)
        ET.SubElement(p, f"{_SSV}Real", value=repr(value))
    return bindings


def _component(root: Element, name: str) -> Element:
    (c,) = [c for c in _system(root).find(f"{_SSD}Elements") if c.get("name") == name]
    return c


def test_the_ssds_stop_time_is_the_default_span(native_ssp: Path, tmp_path: Path) -> None:
    """The DefaultExperiment's stopTime sets the span (fmpy's reader skips the element, so
    the master reads it); 4 s without the element or without its stopTime."""

    def stop_at(value: str | None) -> Edit:
        def edit(root: Element) -> None:
            experiment = root.find(f"{_SSD}DefaultExperiment")
            if value is None:
                root.remove(experiment)
            else:
                experiment.set("stopTime", value)

        return edit

    short = run_ssp(_edited(native_ssp, tmp_path / "short.ssp", stop_at("0.003")))
    assert short.completed and short.config.t_end == 0.003 and len(short.data) == 4

    def no_stop(root: Element) -> None:
        del root.find(f"{_SSD}DefaultExperiment").attrib["stopTime"]

    for name, edit in (("none", stop_at(None)), ("no-stop", no_stop)):
        result = run_ssp(_edited(native_ssp, tmp_path / f"{name}.ssp", edit))
        assert result.config.t_end == 4.0 and len(result.data) == 4001, name


def test_bindings_on_components_and_with_a_prefix(native_ssp: Path, tmp_path: Path) -> None:
    """A component's own binding names its variables bare; a binding's prefix goes before
    every name of its set (on the system: ``plant.``; on a component: part of the name)."""
    from fmpy.ssp.ssd import read_ssd

    from hha_experiments.ssp_master import ssd_parameters

    def edit(root: Element) -> None:
        plant = _component(root, "plant")
        connectors = list(plant).index(plant.find(f"{_SSD}Connectors"))
        plant.insert(connectors + 1, _binding(None, {"q2_0": 0.19}))
        controller = _component(root, "controller")
        controller.append(_binding("surface_", {"gain1": 7.5}))
        (binding,) = _binding("plant.", {"dq3_0": 0.01})  # a second one on the system
        _system(root).find(f"{_SSD}ParameterBindings").append(binding)

    ssp = _edited(native_ssp, tmp_path / "bound.ssp", edit)
    values = ssd_parameters(read_ssd(str(ssp)))
    assert values["plant.q2_0"] == "0.19" and values["controller.surface_gain1"] == "7.5"
    assert values["plant.dq3_0"] == "0.01" and values["plant.q1_0"] == "0.22"
    result = run_ssp(ssp, SspRun(t_end=0.002))
    assert (result.data["q2"][0], result.data["dq3"][0]) == (0.19, 0.01)


def test_the_sample_period_and_the_kind_default_to_the_controller_fmus(
    native_ssp: Path, tmp_path: Path
) -> None:
    """Without them in the SSD: the FMU's start values (1 ms, kind 3 = fsmc-eso)."""

    def edit(root: Element) -> None:
        _drop_parameter("controller.sample_period")(root)
        _drop_parameter("controller.kind")(root)

    result = run_ssp(_edited(native_ssp, tmp_path / "bare.ssp", edit), SspRun(t_end=0.003))
    assert result.completed and result.config.step == 1e-3 and len(result.data) == 4
    assert result.controller == "fsmc-eso"


def test_every_component_instance_is_named_after_its_element(
    native_ssp: Path, monkeypatch
) -> None:
    names: list[str | None] = []
    _changed_sessions(monkeypatch, lambda made, _name: names.append(made.slave.instanceName))
    run_ssp(native_ssp, SspRun(t_end=0.002))
    assert names == ["controller", "plant"]


def test_systems_the_master_cannot_run_are_refused_by_name(
    native_ssp: Path, tmp_path: Path
) -> None:
    import xml.etree.ElementTree as ET

    def nested(root: Element) -> None:
        ET.SubElement(_system(root).find(f"{_SSD}Elements"), f"{_SSD}System", name="inner")

    def signals(root: Element) -> None:  # an element without parameter bindings in fmpy's reader
        elements = _system(root).find(f"{_SSD}Elements")
        ET.SubElement(elements, f"{_SSD}SignalDictionaryReference", name="signals", dictionary="d")

    def leaving(end: str | None, start: str | None) -> Edit:
        def edit(root: Element) -> None:
            attrs = {"startConnector": "q1", "endConnector": "q1"}
            attrs |= {"endElement": end} if end else {}
            attrs |= {"startElement": start} if start else {}
            ET.SubElement(_system(root).find(f"{_SSD}Connections"), f"{_SSD}Connection", attrs)

        return edit

    def no_controller(root: Element) -> None:
        controller = _component(root, "controller")
        controller.set("source", _component(root, "plant").get("source"))

    cases = [
        (nested, r"^SSD element 'inner' is not a component \(nested systems and signal "
         r"dictionaries are not supported\)$"),
        (signals, r"^SSD element 'signals' is not a component \(nested systems and signal "
         r"dictionaries are not supported\)$"),
        (leaving(None, "plant"), r"^connection .* leaves the system \(not supported\)$"),
        (leaving("controller", None), r"^connection .* leaves the system \(not supported\)$"),
        (leaving("controller", "ghost"), r"^connection .* leaves the system"),
        (no_controller, r"^the SSP has no component with the FMU HHAController or "
         r"HHAController_native$"),
    ]  # fmt: skip
    for i, (edit, message) in enumerate(cases):
        with pytest.raises(ValueError, match=message):
            run_ssp(_edited(native_ssp, tmp_path / f"{i}.ssp", edit), SspRun(t_end=0.002))


def test_a_dotted_variable_name_and_a_refused_initialization_are_named(
    native_ssp: Path, monkeypatch
) -> None:
    """The component is the text before the first dot; a component that refuses to
    initialize is named with the FMU's words (the native plant defers its refusals to the
    step, so its instance refuses here by hand)."""
    from fmpy.fmi1 import FMICallException

    from hha_experiments.fmu_session import LogRecord

    with pytest.raises(ValueError, match=r"^component 'controller' has no variable 'a\.b'$"):
        run_ssp(native_ssp, SspRun(parameters={"controller.a.b": 1.0}))

    def refusing(made: FmuSession, name: str) -> None:
        def refuse() -> None:
            made.records.append(LogRecord(3, "no plant today"))
            raise FMICallException("fmi2EnterInitializationMode", 3)

        if name == "plant":
            made.slave.enterInitializationMode = refuse

    _changed_sessions(monkeypatch, refusing)
    with pytest.raises(ValueError, match=r"^plant failed to initialize: HHA_native\.fmu "
                       r"refused to initialize: no plant today$"):  # fmt: skip
        run_ssp(native_ssp, SspRun(t_end=0.002))


def test_a_kind_the_controller_refuses_ends_the_run_under_no_name(native_ssp: Path) -> None:
    """The run is named after the controller's kind; a kind the FMU does not know (it
    refuses it at the first step) leaves the name "controller"."""
    result = run_ssp(native_ssp, SspRun(t_end=0.002, parameters={"controller.kind": 4}))
    assert not result.completed and result.controller == "controller"
    assert "kind = 4 is not allowed" in result.message


def test_extracted_files_already_gone_do_not_end_the_run(
    native_ssp: Path, extracted: list[Path]
) -> None:
    """The SSP's extracted directory removed during the run (each FMU runs from its own
    copy): the run completes, and the cleanup does not fail on the missing directory."""
    import shutil

    result = run_ssp(native_ssp, SspRun(t_end=0.002),
                     lambda n, t: shutil.rmtree(extracted[0]) if n == 0 else None)  # fmt: skip
    assert result.completed and len(result.data) == 3 and not extracted[0].exists()


def _with_shadow(feeds_controller: bool) -> Edit:
    """A second HHA plant, ``shadow``, between the controller and the plant: it steps with
    no thrust (unconnected), or it takes the controller's thrust and feeds the controller
    its q and dq in place of the plant (so it and the plant, alike, move alike)."""
    import copy
    import xml.etree.ElementTree as ET

    def edit(root: Element) -> None:
        elements = _system(root).find(f"{_SSD}Elements")
        plant = _component(root, "plant")
        shadow = copy.deepcopy(plant)
        shadow.set("name", "shadow")
        elements.insert(list(elements).index(plant), shadow)
        if not feeds_controller:
            return
        connections = _system(root).find(f"{_SSD}Connections")
        for c in list(connections):
            if c.get("startElement") == "plant":
                c.set("startElement", "shadow")
            else:
                ET.SubElement(connections, f"{_SSD}Connection", dict(c.attrib, endElement="shadow"))

    return edit


def test_the_recorded_plant_is_the_last_component_and_any_output_may_feed(
    native_ssp: Path, tmp_path: Path
) -> None:
    """With a third component: the rows are the last component's (a shadow plant at rest
    before it changes nothing), and an output nobody records (the shadow's q, dq feeding
    the controller) reaches its input."""
    reference = run_ssp(native_ssp, SspRun(t_end=0.01))
    for feeds in (False, True):
        result = run_ssp(_edited(native_ssp, tmp_path / f"{feeds}.ssp", _with_shadow(feeds)),
                         SspRun(t_end=0.01))  # fmt: skip
        assert result.completed and len(result.data) == 11, feeds
        for column in COLUMNS:
            assert np.array_equal(result.data[column], reference.data[column]), (feeds, column)


def test_a_plant_without_a_disturbance_output_records_nan(
    native_ssp: Path, monkeypatch
) -> None:
    """A plant FMU without ``D1..D3`` (the project's plants all have them: here the plant's
    session hides them from the master) gives NaN columns D and the same other columns."""
    reference = run_ssp(native_ssp, SspRun(t_end=0.01))

    def without_d(made: FmuSession, _name: str) -> None:
        for j in (1, 2, 3):
            made.variables.pop(f"D{j}", None)

    _changed_sessions(monkeypatch, without_d)
    result = run_ssp(native_ssp, SspRun(t_end=0.01))
    assert result.completed and len(result.data) == 11
    for column in COLUMNS:
        if column.startswith("D"):
            assert np.isnan(result.data[column]).all(), column
        else:
            assert np.array_equal(result.data[column], reference.data[column]), column


def test_a_refused_steps_words_are_the_fmus_last_messages_of_any_status(
    native_ssp: Path, monkeypatch
) -> None:
    """The last three messages whatever their status (the plant's core choice is an OK
    message), or "no message" when the FMU logged none."""
    from hha_experiments.fmu_session import FmuCallError

    result = run_ssp(native_ssp, SspRun(t_end=0.01, parameters={"plant.mass_scale": -1.0}))
    assert result.message.startswith("stopped: plant refused the step at t = 0.000000 s "
                                     "(plant core: c (native FMU HHA_native) ")  # fmt: skip

    def silent(made: FmuSession, name: str) -> None:
        def refuse(t: float, h: float) -> None:
            made.records.clear()
            raise FmuCallError("refused", 3)

        if name == "plant":
            made.do_step = refuse

    _changed_sessions(monkeypatch, silent)
    quiet = run_ssp(native_ssp, SspRun(t_end=0.01))
    assert quiet.message == "stopped: plant refused the step at t = 0.000000 s (no message)"
