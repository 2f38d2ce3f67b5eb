"""The dashboard's controls without a browser: typed values refused and reverted with the
reason in the panel, panels off where they do not apply, the copyable command, one
colour per joint, the body in the scene, and the checks made before the server starts
(an unreadable FMU, a busy port, a non-loopback address)."""

from __future__ import annotations

import asyncio
import math
import shlex
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import viser

from dashboard.app import Dashboard, DashboardConfig, command_html
from dashboard.colours import JOINT_RGB, css
from dashboard.controls import NumberControl, clamped, range_refusal
from dashboard.plots import TRACES, TracePanel
from dashboard.scene import LABEL_SCALE, MEMBERS, Body
from dashboard.settings import DashboardSettings, run_settings
from dashboard.startup import PortBusyError, exposure_warning, fmu_problem, is_loopback


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dash() -> Iterator[Dashboard]:
    """A dashboard whose threads are not started (GUI callbacks and the store only)."""
    d = Dashboard(DashboardConfig(port=0, initial=DashboardSettings(controller="smc")))
    try:
        yield d
    finally:
        d.server.stop()


def typed(control: NumberControl, value: float) -> None:
    """What viser does when a browser sends ``value`` for the control: set, then call."""
    control.handle._impl.value = float(value)
    event = viser.GuiEvent(client=None, client_id=1, target=control.handle)  # type: ignore[arg-type]
    asyncio.run(control._on_update(event))


def test_a_refused_typed_value_is_reverted_with_the_reason_in_its_panel(dash: Dashboard) -> None:
    k2 = dash.numbers["surface_gain"][1]
    before = dash.store.snapshot()[1].surface_gain
    typed(k2, -7.0)
    assert k2.handle.value == before[1] and dash.store.snapshot()[1].surface_gain == before
    note = dash.notes["controller"].text
    assert "Not applied" in note and "K2 (1/s) = -7" in note and "range 1 to 200" in note
    typed(k2, 1.0)  # the browser's clamp of -7 when the box is left: refused with it
    assert k2.handle.value == before[1] and dash.store.snapshot()[1].surface_gain == before
    typed(k2, 5000.0)  # beyond the slider
    assert k2.handle.value == before[1] and "5000" in dash.notes["controller"].text
    typed(k2, 200.0)
    assert k2.handle.value == before[1]  # ... and its clamp to the slider's top
    typed(k2, 45.0)  # a value in range runs, and the note goes
    assert dash.store.snapshot()[1].surface_gain[1] == 45.0 and k2.value == 45.0
    assert dash.notes["controller"].text == ""
    assert dash.notes["eso"].text == "" and dash.notes["plant"].text == ""


def test_a_value_the_library_refuses_is_reverted_in_the_panel_being_edited() -> None:
    d = Dashboard(DashboardConfig(port=0, initial=DashboardSettings(controller="smc-eso")))
    try:
        w1 = d.numbers["eso_bandwidth"][0]
        typed(w1, 2000.0)  # in the slider's range, but the euler observer is unstable
        assert d.store.snapshot()[1].eso_bandwidth[0] == 80.0 and w1.handle.value == 80.0
        assert "unstable" in d.notes["eso"].text and d.notes["controller"].text == ""
        typed(d.numbers["payload_mass"][0], -1.0)
        assert "payload (kg) = -1" in d.notes["plant"].text
    finally:
        d.server.stop()


def test_the_clamp_rule_matches_the_browser_box() -> None:
    assert clamped(-7.0, 1.0, 200.0) == 1.0 and clamped(5000.0, 1.0, 200.0) == 200.0
    assert range_refusal("K2", 30.0, 1.0, 200.0) == ""
    assert "not a number" in range_refusal("K2", float("nan"), 1.0, 200.0)


def test_a_loaded_value_beyond_a_slider_grows_it(dash: Dashboard) -> None:
    wide = DashboardSettings(controller="smc", surface_gain=(30.0, 350.0, 30.0))
    text = run_settings(wide).to_toml()
    dash.load_settings(text)
    k2 = dash.numbers["surface_gain"][1]
    assert k2.handle.max == 350.0 and k2.handle.value == 350.0
    typed(k2, 300.0)  # the grown range accepts what it shows
    assert dash.store.snapshot()[1].surface_gain[1] == 300.0


def test_panels_that_do_not_apply_are_off_and_say_why(dash: Dashboard) -> None:
    assert all(h.disabled for h in dash.sliders["eso_bandwidth"])  # SMC: no observer
    assert "no observer" in dash.eso_md.content and not dash.analysis_md.visible
    assert dash.reading.disabled and "FSMC-ESO only" in dash.reading_md.content
    typed(dash.numbers["eso_bandwidth"][0], 90.0)  # its box still takes text
    assert dash.store.snapshot()[1].eso_bandwidth[0] == 80.0
    assert "no observer" in dash.notes["eso"].text
    dash.controller.value = "fsmc-eso"
    assert not any(h.disabled for h in dash.sliders["eso_bandwidth"])
    assert dash.eso_md.content == "" and dash.analysis_md.visible
    assert not dash.reading.disabled and dash.reading_md.content == ""
    assert all(h.disabled for h in dash.sliders["switching_gain"])  # the fuzzy lambda


def test_the_command_is_wrapped_runnable_and_has_a_copy_button() -> None:
    command = run_settings(DashboardSettings()).command_line()
    page = command_html(command)
    assert "Copy command" in page and "navigator.clipboard" in page
    text = page.split("<pre", 1)[1].split(">", 1)[1].split("</pre>", 1)[0]
    import html

    shown = html.unescape(text)
    lines = shown.splitlines()
    assert len(lines) > 5 and all(line.count("--set") <= 3 for line in lines)  # one key a line
    assert "  --set K1=30.0 --set K2=30.0 --set K3=30.0 \\" in lines  # or one per joint
    assert all(line.endswith(" \\") for line in lines[:-1])
    assert shlex.split(shown.replace("\\\n", " ")) == shlex.split(command)  # runs as shown


def test_one_colour_per_joint_in_the_scene_and_the_traces() -> None:
    tubes = {m.label: m.colour for m in MEMBERS if m.label.startswith("slip tube")}
    assert tubes == {f"slip tube S{j + 1}": JOINT_RGB[j] for j in range(3)}
    server = viser.ViserServer(port=0)
    try:
        panel = TracePanel(server)
        for spec in TRACES:
            props = panel.handles[spec.key]._impl.props
            strokes = [s.get("stroke") for s in props.series[1:]]
            wanted = [css(JOINT_RGB[n % 3]) for n in range(len(spec.labels))]
            if spec.envelope:  # a low and a high edge per joint, and a translucent band
                assert strokes == [c for c in wanted for _ in (0, 1)]
                assert [b["fill"] for b in props.bands] == [
                    css(JOINT_RGB[n], 0.3) for n in range(3)
                ]
            else:
                assert strokes == wanted
            assert props.padding[0] > 0 and props.axes[1]["size"] >= 64  # labels unclipped
    finally:
        server.stop()


def test_the_scene_has_a_body_and_a_thin_hand_and_owns_its_nodes() -> None:
    radius = {m.label: m.radius for m in MEMBERS}
    assert radius["hand DI"] < 0.5 * radius["slip tube S1"]
    assert LABEL_SCALE >= 1.5
    server = viser.ViserServer(port=0)
    try:
        body = Body(server)
        names = {"/body/torso", "/body/head", "/body/shoulder_mount"}
        assert names <= set(server.scene._handle_from_node_name)
        body.remove()
        assert not names & set(server.scene._handle_from_node_name)
    finally:
        server.stop()


def test_an_unreadable_fmu_is_refused_before_the_server_starts(tmp_path: Path) -> None:
    fake = tmp_path / "fake.fmu"
    fake.write_text("not a zip")
    assert "not a readable FMU" in (fmu_problem(fake) or "")
    run = subprocess.run(
        [sys.executable, "-m", "hha_cli", "dashboard", "--fmu", str(fake), "--duration", "1"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2
    errors = run.stderr.strip().splitlines()
    # refused while parsing (hha_cli.args.fmu_argument: not a zip archive) before the
    # start's fmu_problem sees it: one line naming --fmu and the file either way
    assert len(errors) == 1 and "--fmu" in errors[0] and "fake.fmu" in errors[0], errors
    assert "running at" not in run.stdout and "Traceback" not in run.stderr


def test_a_busy_port_is_refused_not_moved(hha_fmu_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortBusyError, match=f"port {port} on 127.0.0.1 is in use"):
            Dashboard(DashboardConfig(port=port))
        run = subprocess.run(
            [sys.executable, "-m", "hha_cli", "dashboard", "--fmu", str(hha_fmu_path), "--port",
             str(port), "--duration", "1"],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    assert run.returncode == 2 and "running at" not in run.stdout
    assert f"error: --port {port}: port {port} on 127.0.0.1 is in use" in run.stderr


def test_a_non_loopback_host_is_warned_about() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert exposure_warning("127.0.0.1", 8080) is None
    for host in ("0.0.0.0", "192.168.1.5", "myhost"):
        line = exposure_warning(host, 8095)
        assert line is not None and "\n" not in line
        assert "no authentication" in line and "ssh -L 8095:127.0.0.1:8095" in line


def test_the_pixel_ratio_rides_on_the_address_and_bad_ones_are_refused() -> None:
    assert DashboardConfig().address(8080) == "http://127.0.0.1:8080"
    assert DashboardConfig(pixel_ratio=0.5).address(8081) == "http://127.0.0.1:8081/?fixedDpr=0.5"
    assert DashboardConfig(host="0.0.0.0", pixel_ratio=1).address(1) == (
        "http://127.0.0.1:1/?fixedDpr=1"
    )
    for bad in (0.0, 0.05, 4.5, math.nan, math.inf, "0.5"):
        with pytest.raises(ValueError, match="pixel_ratio must be None or a number in"):
            DashboardConfig(pixel_ratio=bad)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="software_pixel_ratio must be None or a number"):
            DashboardConfig(software_pixel_ratio=bad)  # type: ignore[arg-type]
    assert DashboardConfig().software_pixel_ratio == 0.5
    assert DashboardConfig(software_pixel_ratio=None).software_pixel_ratio is None


def test_the_page_script_carries_its_ratio_and_survives_html_quoting() -> None:
    import html
    import re

    from dashboard.page_script import SOFTWARE_RENDERERS, page_script, page_script_html

    assert "const ratio = 0.5;" in page_script(0.5)
    assert "const ratio = null;" in page_script(None)
    assert all(json_name in page_script(0.75) for json_name in
               (f'"{n}"' for n in SOFTWARE_RENDERERS))  # fmt: skip
    element = page_script_html(0.75)
    onload = re.search(r'onload="([^"]*)"', element)
    assert onload is not None and html.unescape(onload.group(1)) == page_script(0.75)
