"""The dashboard in a real headless Chromium (Debian's ``/usr/bin/chromium``, via Playwright).

One dashboard (in-process server, real FMU) and one browser serve the module; the
tests run in order and drive the GUI as a user would: drag a slider, pick from a
dropdown, click buttons, type a value. A screenshot goes to ``test-artifacts/``.
"""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import Browser, Page, sync_playwright
from playwright.sync_api import Error as PlaywrightError

from dashboard.app import Dashboard, DashboardConfig
from dashboard.page_script import SETTLED
from dashboard.settings import RunState
from dashboard.sim_thread import SimulationConfig

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"
VIEWPORT = {"width": 1600, "height": 1000}


def wait_until(condition: Callable[[], bool], timeout: float = 60.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what or 'a condition'}")
        time.sleep(0.05)


def open_page(pg: Page, address: str) -> None:
    """Open the dashboard at ``address`` and wait until the page stays (a software-WebGL
    browser, as here, first reopens it at the lower pixel ratio: dashboard.page_script)."""
    pg.goto(address)
    pg.wait_for_function(SETTLED, timeout=120000)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


PARETO_POINT = (
    'controller = "smc-eso"\nt_end = 4.0\nstep = 0.001\nK1 = 296.0\nK2 = 33.0\nLambda3 = 2.5\n'
)  # K1 beyond the slider's end (200): the slider grows to it


@pytest.fixture(scope="module")
def dashboard(hha_fmu_path: Path, tmp_path_factory) -> Iterator[Dashboard]:
    pareto = tmp_path_factory.mktemp("pareto")  # as hha tune writes OUT/pareto
    (pareto / "trial-0007.toml").write_text(PARETO_POINT)
    cfg = DashboardConfig(
        port=free_port(), simulation=SimulationConfig(fmu_path=hha_fmu_path, apply_interval=0.2),
        pareto_dir=pareto,
    )
    with Dashboard(cfg) as dash:
        yield dash


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium package")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(browser: Browser, dashboard: Dashboard) -> Iterator[Page]:
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    pg = context.new_page()
    open_page(pg, dashboard.url)
    yield pg
    context.close()


def control_id(page: Page, label: str) -> str:
    """The element id a GUI label points to (as a screen reader finds the control)."""
    found = page.locator("label", has_text=label).first.get_attribute("for")
    assert found, f"no GUI control labelled {label!r}"
    return found


def drag_slider(page: Page, label: str, fraction: float) -> None:
    """Drag the slider's thumb with the mouse to ``fraction`` of its track."""
    root = page.locator(f"[id='{control_id(page, label)}']")
    thumb = root.locator("[role=slider]")
    box = root.bounding_box()
    tb = thumb.bounding_box()
    page.mouse.move(tb["x"] + tb["width"] / 2, tb["y"] + tb["height"] / 2)
    page.mouse.down()
    y = box["y"] + box["height"] / 2
    for k in range(1, 4):  # a few intermediate positions, as a hand drags
        page.mouse.move(box["x"] + box["width"] * fraction * k / 3, y)
    page.mouse.up()


def choose(page: Page, label: str, option: str) -> None:
    page.locator(f"[id='{control_id(page, label)}']").click()
    page.get_by_role("option", name=option, exact=True).click()


def status_text(page: Page) -> str:
    return page.locator("body").inner_text()


def test_page_shows_the_3d_canvas_the_gui_and_traces(page: Page, dashboard: Dashboard) -> None:
    page.wait_for_selector("canvas", timeout=120000)
    page.get_by_text("Controller").first.wait_for(timeout=120000)
    page.get_by_text("tracking error e = qd - q (mm)").wait_for(timeout=120000)
    wait_until(lambda: "running" in status_text(page), what="the running status in the page")
    assert "Plant FMU: HHA (pythonfmu, plant core c)" in status_text(page)  # which FMU runs
    # the WebGL canvas is the largest one; it must draw something (not one flat colour)
    canvases = page.locator("canvas")
    sizes = [canvases.nth(k).bounding_box() for k in range(canvases.count())]
    big = max(range(len(sizes)), key=lambda k: sizes[k]["width"] * sizes[k]["height"])
    png = canvases.nth(big).screenshot()
    from io import BytesIO

    from PIL import Image

    image = np.asarray(Image.open(BytesIO(png)).convert("RGB")).reshape(-1, 3)
    assert len(np.unique(image // 16, axis=0)) > 20, "the 3D view renders nothing"
    assert dashboard.sim.is_alive()


def test_slider_drag_changes_the_running_gain_and_the_trace(
    page: Page, dashboard: Dashboard
) -> None:
    choose(page, "Controller", "smc-eso")
    store = dashboard.store
    wait_until(lambda: store.status().controller == "smc-eso", what="smc-eso in use")
    slider = dashboard.sliders["switching_gain"][0]
    assert slider.value == 3.0  # the paper's SMC-ESO Lambda1
    drag_slider(page, "Lambda1", 0.3)
    wait_until(lambda: slider.value > 15.0, what="the slider value on the server")
    wanted = slider.value
    wait_until(
        lambda: store.status().controller_config.fixed_gain[0] == wanted,
        what="the simulation thread using the new Lambda1",
    )
    t_applied = store.status().applied_time
    lam = dashboard.plots.handles["lambda"]

    def trace_shows_new_value() -> bool:
        t, low, high = lam.data[0], lam.data[1], lam.data[2]  # lambda1's band per column
        margin = 0.02  # a column is 10 ms wide: these columns lie wholly after / before
        after, before = t >= t_applied + margin, t < t_applied - margin
        return (
            after.sum() > 5 and bool(np.all(low[after] == wanted))
            and bool(np.all(high[after] == wanted)) and bool(np.any(low[before] != wanted))
        )  # fmt: skip

    wait_until(trace_shows_new_value, what="the lambda1 trace stepping to the new value")


def test_switch_controller_pause_and_resume(page: Page, dashboard: Dashboard) -> None:
    store = dashboard.store
    choose(page, "Controller", "fsmc-eso")
    wait_until(lambda: store.status().controller == "fsmc-eso", what="fsmc-eso in use")
    lam1 = page.locator(f"[id='{control_id(page, 'Lambda1')}']")
    wait_until(  # the fuzzy scheduler sets lambda: the slider is off
        lambda: lam1.evaluate("e => e.outerHTML.includes('disabled')"),
        what="the Lambda1 slider disabled",
    )
    page.get_by_role("button", name="Pause", exact=True).click()
    wait_until(lambda: store.status().state is RunState.PAUSED, what="paused")
    wait_until(lambda: "paused" in status_text(page), what="paused in the page")
    t = store.status().time
    time.sleep(0.5)
    assert store.status().time == t
    page.get_by_role("button", name="+10", exact=True).click()
    wait_until(lambda: store.status().time >= t + 0.0099, what="ten single steps")
    page.get_by_role("button", name="Resume", exact=True).click()
    wait_until(lambda: store.status().time > t + 0.3, what="time running again")
    assert store.status().state is RunState.RUNNING


def test_second_tab_sees_and_steers_the_same_run(
    page: Page, browser: Browser, dashboard: Dashboard
) -> None:
    context = browser.new_context(viewport=VIEWPORT)
    other = context.new_page()
    try:
        open_page(other, dashboard.url)
        other.get_by_text("Controller").first.wait_for(timeout=120000)  # slow when loaded
        ctrl = control_id(other, "Controller")
        wait_until(
            lambda: other.locator(f"[id='{ctrl}']").input_value() == "fsmc-eso",
            what="the second tab's controller dropdown",
        )
        run = f"run {dashboard.store.status().run_id}"
        wait_until(lambda: run in status_text(other), what="the same run in the second tab")
        # steer from the second tab; the first tab follows
        choose(other, "Controller", "smc")
        wait_until(lambda: dashboard.store.status().controller == "smc", what="smc from tab 2")
        first = control_id(page, "Controller")
        wait_until(
            lambda: page.locator(f"[id='{first}']").input_value() == "smc",
            what="the first tab showing smc",
        )
    finally:
        context.close()


def test_divergence_is_reported_and_reset_recovers(page: Page, dashboard: Dashboard) -> None:
    store = dashboard.store
    if store.status().controller != "smc":  # as the test before leaves it
        choose(page, "Controller", "smc")
    wait_until(lambda: store.status().controller == "smc", what="smc in use")
    slider = page.locator(f"[id='{control_id(page, 'payload (kg)')}']")
    box = slider.locator("..").locator("input[type=text]")  # the number box beside it
    box.fill("5")
    box.press("Enter")
    wait_until(lambda: store.status().state is RunState.STOPPED, timeout=40, what="divergence")
    wait_until(lambda: "Run stopped" in status_text(page), what="the reason in the page")
    assert "diverged" in status_text(page) and dashboard.sim.is_alive()
    box.fill("0")
    box.press("Enter")
    wait_until(lambda: store.snapshot()[1].payload_mass == 0.0, what="payload back to 0")
    run_id = store.status().run_id
    page.get_by_role("button", name="Reset", exact=True).click()
    wait_until(
        lambda: store.status().run_id == run_id + 1 and store.status().state is RunState.RUNNING,
        what="a new run after reset",
    )
    wait_until(lambda: store.status().time > 1.0, what="the new run advancing")


def test_export_and_screenshot(page: Page, dashboard: Dashboard) -> None:
    with page.expect_download(timeout=90000) as info:
        page.get_by_role("button", name="Export run to CSV", exact=True).click()
    path = info.value.path()
    header = Path(path).read_text().splitlines()[0]
    assert header.startswith("time,q1,q2,q3")
    choose(page, "Controller", "fsmc-eso")
    wait_until(lambda: dashboard.store.status().controller == "fsmc-eso", what="fsmc-eso")
    wait_until(lambda: dashboard.store.status().time > 3.5, what="a few seconds of traces")
    for _ in range(5):  # close notifications (e.g. "software WebGL") before the screenshot
        buttons = page.locator("button.mantine-Notification-closeButton")
        if buttons.count() == 0:
            break
        with contextlib.suppress(PlaywrightError):  # it may fade out by itself
            buttons.first.click(timeout=2000)
    time.sleep(1.0)  # let the notification fade out and the plots catch up
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "dashboard.png"))
    assert (ARTIFACTS / "dashboard.png").stat().st_size > 50_000


def slider_shows(page: Page, label: str) -> float:
    """The value a slider's thumb shows in the page (its aria-valuenow)."""
    thumb = page.locator(f"[id='{control_id(page, label)}']").locator("[role=slider]")
    return float(thumb.get_attribute("aria-valuenow"))


def test_lambda_controls_show_the_live_fuzzy_lambda(page: Page, dashboard: Dashboard) -> None:
    store = dashboard.store
    choose(page, "Controller", "fsmc-eso")
    wait_until(lambda: store.status().controller == "fsmc-eso", what="fsmc-eso in use")

    def live() -> float:
        row = dashboard.sim.history.latest()
        return float(row["lambda1"])

    seen: set[float] = set()

    def page_follows() -> bool:
        shown = slider_shows(page, "Lambda1")
        seen.add(shown)
        return abs(shown - live()) < 1.0 and len(seen) >= 3  # read-only and updating

    wait_until(page_follows, timeout=30, what="Lambda1 following the live fuzzy lambda")
    assert page.locator(f"[id='{control_id(page, 'Lambda1')}']").evaluate(
        "e => e.outerHTML.includes('data-disabled')"
    )
    choose(page, "Controller", "smc")
    wait_until(lambda: slider_shows(page, "Lambda1") == 16.0, what="the SMC's fixed Lambda1")
    wait_until(lambda: store.status().controller == "smc", what="smc in use")
    time.sleep(1.0)  # readouts run at 2 Hz: the live display must not come back
    assert slider_shows(page, "Lambda1") == 16.0
    assert store.snapshot()[1].smc_switching_gain[0] == 16.0


def test_thrust_trace_is_a_min_max_envelope(page: Page, dashboard: Dashboard) -> None:
    """SMC's bang-bang thrust: every plot column of the tau chart carries the band."""
    store = dashboard.store
    choose(page, "Controller", "smc")
    wait_until(lambda: store.status().controller == "smc", what="smc in use")
    t0 = store.status().time
    wait_until(lambda: store.status().time > t0 + 1.5, timeout=60, what="1.5 s of SMC")
    # paused, and a chart drawn after the pause: the chart and the rows read below come
    # from the same history, whatever the load (a chart drawn before a restart or from
    # rows still running could not be compared with the rows read later)
    store.set_paused(True)
    try:
        wait_until(lambda: store.status().state is RunState.PAUSED, what="the run paused")
        before = dashboard.plots.handles["tau"].data
        wait_until(lambda: dashboard.plots.handles["tau"].data is not before, timeout=60,
                   what="the tau chart drawn while paused")  # fmt: skip
        data = dashboard.plots.handles["tau"].data
        rows = dashboard.sim.history.last(round((dashboard.config.plots.window + 5.0) / 1e-3))
    finally:
        store.set_paused(False)
    mid = data[0]  # one point per column (its middle time): tau1's low and high there
    recent = mid >= mid[-1] - 1.0  # the last second of columns
    lows, highs = data[1][recent], data[2][recent]
    band = highs - lows
    t = rows["time"]
    half = (mid[1] - mid[0]) / 2
    span = (t >= mid[recent][0] - half - 1e-9) & (t <= mid[recent][-1] + half + 1e-9)
    tail = rows[span]["tau1"]
    assert np.max(highs) == pytest.approx(np.max(tail), abs=1e-9)
    assert np.min(lows) == pytest.approx(np.min(tail), abs=1e-9)
    assert np.median(band) > 0.5 * (np.max(tail) - np.min(tail))  # the band, not a line
    page.wait_for_selector("canvas", timeout=10000)


def test_save_and_load_settings(page: Page, dashboard: Dashboard, tmp_path: Path) -> None:
    from hha_experiments.settings import parse_settings

    store = dashboard.store
    choose(page, "Controller", "smc-eso")
    wait_until(lambda: store.status().controller == "smc-eso", what="smc-eso in use")
    with page.expect_download(timeout=90000) as info:
        page.get_by_role("button", name="Save settings", exact=True).click()
    saved = parse_settings(Path(info.value.path()).read_text())
    current = store.snapshot()[1]
    assert saved.controller == "smc-eso"
    assert saved.parameters["Lambda1"] == current.eso_switching_gain[0]
    assert saved.parameters["K1"] == current.surface_gain[0]
    assert "--set controller=smc-eso" in page.locator("pre.hha-command").inner_text()
    changed = saved.replace({"K2": 27.0, "payload_mass": 0.4, "boundary_layer": 0.01})
    path = tmp_path / "case.toml"
    path.write_text(changed.to_toml())
    run_id = store.status().run_id
    page.locator("input[type=file]").set_input_files(str(path))
    wait_until(lambda: store.status().run_id > run_id, what="the run restarting from the file")
    wait_until(lambda: store.status().controller_config.surface_gain[1] == 27.0, what="K2")
    assert store.status().plant.payload_mass == 0.4
    assert store.status().controller_config.boundary_layer == 0.01
    wait_until(lambda: slider_shows(page, "K2") == 27.0, what="the K2 slider in the page")
    bad = tmp_path / "bad.toml"
    bad.write_text("K2 = -1\n")
    page.locator("input[type=file]").set_input_files(str(bad))
    wait_until(lambda: "Not loaded" in status_text(page), what="the refusal in the page")
    assert "K2" in status_text(page) and store.snapshot()[1].surface_gain[1] == 27.0


def number_box(page: Page, label: str):  # type: ignore[no-untyped-def]
    """The number box beside the slider labelled ``label``."""
    return page.locator(f"[id='{control_id(page, label)}']").locator("..").locator(
        "input[type=text]"
    )


def test_typed_values_are_refused_reverted_and_explained(page: Page, dashboard: Dashboard) -> None:
    """A refused, an empty and an out-of-range value typed into K2's box: afterwards the
    box and the run agree (the emptied box shows the running value again once left), and
    a refusal's reason shows in the Controller panel beside the box."""
    store = dashboard.store
    choose(page, "Controller", "smc")
    wait_until(lambda: store.status().controller == "smc", what="smc in use")
    running = store.snapshot()[1].surface_gain[1]
    box = number_box(page, "K2 (1/s)")

    def agree() -> bool:
        run = store.status().controller_config.surface_gain[1]
        return box.input_value() == f"{run:g}" and slider_shows(page, "K2 (1/s)") == run

    note = page.get_by_text("Not applied:").first
    for text, reason in (("-7", "K2 (1/s) = -7"), ("5000", "K2 (1/s) = 5000")):
        box.fill(text)
        box.press("Tab")
        wait_until(lambda r=reason: r in status_text(page), what=f"the reason for {text}")
        wait_until(agree, what=f"the box back at the running K2 after {text}")
        assert store.snapshot()[1].surface_gain[1] == running
        note.wait_for(timeout=10000)
        near = note.bounding_box()
        at = box.bounding_box()
        # in view while the box is: under it, in the same (Controller) panel, on screen
        assert near is not None and 0 < near["y"] - at["y"] < 400
        assert near["y"] + near["height"] <= VIEWPORT["height"]
    box.fill("")
    box.press("Tab")  # leaving the empty box: the page types the running value back
    wait_until(lambda: box.input_value() == f"{running:g}", what="the emptied box refilled")
    wait_until(agree, what="the box and the run agree after the empty box")
    assert store.snapshot()[1].surface_gain[1] == running
    box.fill("45")
    box.press("Tab")
    wait_until(lambda: store.status().controller_config.surface_gain[1] == 45.0, what="K2 = 45")
    wait_until(agree, what="the box and the run at 45")
    wait_until(lambda: "Not applied:" not in status_text(page), what="the note cleared")


def test_eso_panel_is_off_for_smc_and_its_note_shows_there(
    page: Page, dashboard: Dashboard
) -> None:
    choose(page, "Controller", "smc")
    wait_until(lambda: dashboard.store.status().controller == "smc", what="smc in use")
    page.get_by_text("the SMC has no observer. These bandwidths").wait_for(timeout=120000)
    w1 = page.locator(f"[id='{control_id(page, 'w0_1 (rad/s)')}']")
    wait_until(lambda: w1.evaluate("e => e.outerHTML.includes('disabled')"), what="w0_1 off")
    page.get_by_text("Fuzzy reading: FSMC-ESO only").wait_for(timeout=120000)
    choose(page, "Controller", "smc-eso")
    wait_until(lambda: dashboard.store.status().controller == "smc-eso", what="smc-eso in use")
    box = number_box(page, "w0_1 (rad/s)")
    box.fill("2000")  # the euler observer is unstable there: refused by the library
    box.press("Tab")
    wait_until(lambda: "unstable" in status_text(page), what="the library's reason")
    note = page.get_by_text("Not applied:").first
    near, at = note.bounding_box(), box.bounding_box()
    assert 0 < near["y"] - at["y"] < 200  # under the w0 boxes, in the ESO panel
    wait_until(lambda: box.input_value() == "80", what="w0_1 back at 80")
    assert dashboard.store.status().controller_config.observer.eso_bandwidth[0] == 80.0


def test_copy_button_copies_the_command(browser: Browser, dashboard: Dashboard) -> None:
    context = browser.new_context(viewport=VIEWPORT)
    context.grant_permissions(["clipboard-read", "clipboard-write"], origin=dashboard.url)
    pg = context.new_page()
    try:
        open_page(pg, dashboard.url)
        button = pg.get_by_role("button", name="Copy command")
        button.wait_for(timeout=120000)
        button.scroll_into_view_if_needed()
        shown = pg.locator("pre.hha-command").inner_text()
        pg.evaluate("navigator.clipboard.writeText('')")
        button.click()
        wait_until(lambda: pg.evaluate("navigator.clipboard.readText()") != "", what="a copy")
        copied = pg.evaluate("navigator.clipboard.readText()")
        assert copied == shown and copied.startswith("hha simulate \\\n  --set controller=")
        pre = pg.locator("pre.hha-command").bounding_box()
        assert pre["width"] < 300  # wrapped inside the panel, not one long line
    finally:
        context.close()


def test_a_pareto_point_loads_from_the_dropdown(page: Page, dashboard: Dashboard) -> None:
    """``hha dashboard --pareto DIR``: choosing a settings file restarts the run from it."""
    store = dashboard.store
    run_id = store.status().run_id
    choose(page, "Pareto point", "trial-0007.toml")
    wait_until(lambda: store.status().run_id > run_id, what="the run restarting from the file")
    wait_until(lambda: store.status().controller_config.surface_gain[1] == 33.0, what="K2")
    assert store.status().controller == "smc-eso"
    assert store.status().controller_config.fixed_gain[2] == 2.5
    assert store.status().controller_config.surface_gain[0] == 296.0
    wait_until(lambda: "Loaded trial-0007.toml" in status_text(page), what="the message")


def test_a_pixel_ratio_on_the_address_sets_the_canvas_resolution(
    browser: Browser, dashboard: Dashboard
) -> None:
    """``DashboardConfig.pixel_ratio`` (``--pixel-ratio``) rides on the address: at 0.5
    the 3D canvas holds half the CSS width in pixels (a quarter of the pixels to draw)."""
    import dataclasses

    address = dataclasses.replace(dashboard.config, pixel_ratio=0.5).address(dashboard.port)
    context = browser.new_context(viewport=VIEWPORT)
    try:
        pg = context.new_page()
        open_page(pg, address)
        pg.wait_for_selector("canvas", timeout=120000)
        wait_until(lambda: abs(_canvas_ratio(pg) - 0.5) < 0.01, what="the canvas at half")
    finally:
        context.close()


def _canvas_ratio(pg: Page) -> float:
    """Canvas pixels per CSS pixel of the 3D view (the widest canvas holding pixels)."""
    return pg.evaluate(
        "() => { const c = Array.from(document.querySelectorAll('canvas'))"
        ".filter(c => c.width > 0).sort((a, b) => b.clientWidth - a.clientWidth)[0];"
        " return c ? c.width / c.clientWidth : 0; }"
    )


def test_a_software_webgl_page_reopens_itself_at_the_lower_pixel_ratio(
    browser: Browser, dashboard: Dashboard
) -> None:
    """This headless Chromium draws WebGL in software (SwiftShader): a page opened at the
    plain address reopens itself once at ``software_pixel_ratio`` (0.5); an address that
    sets a ratio (``--pixel-ratio 1``) is kept as it is."""
    import dataclasses

    context = browser.new_context(viewport=VIEWPORT)
    try:
        pg = context.new_page()
        renderer = pg.evaluate(
            "() => { const gl = document.createElement('canvas').getContext('webgl');"
            " const i = gl.getExtension('WEBGL_debug_renderer_info');"
            " return gl.getParameter(i.UNMASKED_RENDERER_WEBGL); }"
        )
        assert "SwiftShader" in renderer, renderer  # what the switch is for
        open_page(pg, dashboard.url)
        assert "fixedDpr=0.5" in pg.url and dashboard.config.software_pixel_ratio == 0.5
        pg.wait_for_selector("canvas", timeout=120000)
        wait_until(lambda: abs(_canvas_ratio(pg) - 0.5) < 0.01, what="the canvas at 0.5")
        kept = dataclasses.replace(dashboard.config, pixel_ratio=1.0).address(dashboard.port)
        open_page(pg, kept)
        assert pg.url.endswith("fixedDpr=1")
        wait_until(lambda: abs(_canvas_ratio(pg) - 1.0) < 0.01, what="the canvas at 1")
    finally:
        context.close()
