"""Remake the dashboard's screenshot (``docs/dashboard.png``) from the running dashboard.

Starts the dashboard in process (the real FMU, FSMC-ESO, real time), opens it in a
headless Chromium (Debian's ``/usr/bin/chromium`` through Playwright, as the browser
tests do) at 1600 x 1000 px, waits for a few simulated seconds of traces, closes
viser's notices and saves the page. Beside the picture it writes the digest of the
dashboard's code (``dashboard.code_digest``) it was taken from, to
``docs/dashboard.png.sha256``; ``tests/test_dashboard_docs.py`` fails when the code has
changed since, so the picture cannot drift from the page it shows.

    .venv/bin/python scripts/dashboard_screenshot.py [--out docs/dashboard.png]
        [--fmu python|native|PATH] [--controller fsmc-eso] [--seconds 4] [--no-digest]
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import time
from pathlib import Path

from hha_vocabulary import CONTROLLER_NAMES

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
VIEWPORT = {"width": 1600, "height": 1000}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(condition, timeout: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise SystemExit(f"error: timed out waiting for {what}")
        time.sleep(0.05)


def _close_notices(page) -> None:  # type: ignore[no-untyped-def]
    from playwright.sync_api import Error as PlaywrightError

    with contextlib.suppress(PlaywrightError):  # it comes a moment after the page
        page.locator("button.mantine-Notification-closeButton").first.wait_for(timeout=15_000)
    for _ in range(5):  # e.g. viser's "software WebGL" notice
        buttons = page.locator("button.mantine-Notification-closeButton")
        if buttons.count() == 0:
            return
        with contextlib.suppress(PlaywrightError):  # it may fade out by itself
            buttons.first.click(timeout=2000)


def take(out: Path, fmu: Path, controller: str, seconds: float) -> None:
    """Run the dashboard and save a screenshot of it at ``out`` (PNG)."""
    from playwright.sync_api import sync_playwright

    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.page_script import SETTLED
    from dashboard.settings import DashboardSettings
    from dashboard.sim_thread import SimulationConfig

    cfg = DashboardConfig(
        port=_free_port(), simulation=SimulationConfig(fmu_path=fmu),
        initial=DashboardSettings(controller=controller),
        pixel_ratio=1.0,  # crisp, as with a GPU (not the software-WebGL switch to 0.5)
    )  # fmt: skip
    with Dashboard(cfg) as dash, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_context(viewport=VIEWPORT).new_page()
            page.goto(dash.url)
            page.wait_for_function(SETTLED, timeout=60_000)
            page.wait_for_selector("canvas", timeout=60_000)
            _wait(lambda: dash.store.status().time > seconds, 120, f"{seconds:g} simulated s")
            _wait(lambda: "analysis pending" not in page.locator("body").inner_text(), 60,
                  "the observer analysis")  # fmt: skip
            _close_notices(page)
            # viser's notice about the headless browser's software WebGL is about this
            # browser, not the dashboard: kept out of the picture if it is still fading
            page.add_style_tag(content=".mantine-Notification-root { display: none !important; }")
            page.wait_for_timeout(1500)  # the charts catch up
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
        finally:
            browser.close()


def main() -> None:
    from fmu.select import resolve_fmu

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "dashboard.png",
                        help="PNG to write (default docs/dashboard.png)")  # fmt: skip
    parser.add_argument("--fmu", default="python", help="python, native or an FMU file")
    parser.add_argument("--controller", default="fsmc-eso", choices=CONTROLLER_NAMES)
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated s before the shot")
    parser.add_argument("--no-digest", action="store_true",
                        help="do not write the code digest beside the picture")  # fmt: skip
    args = parser.parse_args()
    take(args.out, resolve_fmu(args.fmu), args.controller, args.seconds)
    print(f"wrote {args.out}")
    if not args.no_digest:
        from dashboard import code_digest

        digest = args.out.with_name(args.out.name + ".sha256")
        digest.write_text(code_digest() + "\n")
        print(f"wrote {digest}")


if __name__ == "__main__":
    main()
