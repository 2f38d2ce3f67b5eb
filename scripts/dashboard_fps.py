"""Frames per second the dashboard page draws in headless Chromium, with one or more tabs.

Starts the dashboard in process (the real FMU, FSMC-ESO, real time), opens ``--tabs``
pages on it in one headless Chromium (Debian's ``/usr/bin/chromium`` through Playwright,
the browser tests' flags, software WebGL), each in its own window, and counts the
animation frames (``requestAnimationFrame`` callbacks: the frames the page gets to draw)
of every tab over the same ``--seconds``. Prints frames/s per tab and the machine's load
average (the machine may be shared: a rate means little without it).

    .venv/bin/python scripts/dashboard_fps.py [--tabs 2] [--seconds 10]
        [--fmu python|native|PATH] [--controller fsmc-eso] [--pixel-ratio 0.5]
"""

from __future__ import annotations

import argparse
import os
import socket
import time
from pathlib import Path

from hha_vocabulary import CONTROLLER_NAMES

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
COUNTER = """
window.__frames = 0;
const tick = () => { window.__frames += 1; requestAnimationFrame(tick); };
requestAnimationFrame(tick);
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(fmu: Path, controller: str, tabs: int, seconds: float, rates: dict) -> str:
    """Open ``tabs`` pages, count their frames over ``seconds``; the report as text.
    ``rates``: DashboardConfig fields to override (frame_rate, plot_rate, pixel_ratio)."""
    from playwright.sync_api import sync_playwright

    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.page_script import SETTLED
    from dashboard.settings import DashboardSettings
    from dashboard.sim_thread import SimulationConfig

    cfg = DashboardConfig(
        port=_free_port(), simulation=SimulationConfig(fmu_path=fmu),
        initial=DashboardSettings(controller=controller), **rates,
    )  # fmt: skip
    with Dashboard(cfg) as dash, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            pages = []
            for _ in range(tabs):
                page = browser.new_context(viewport={"width": 1600, "height": 1000}).new_page()
                page.add_init_script(COUNTER)
                page.goto(dash.url)
                page.wait_for_function(SETTLED, timeout=60_000)  # after its pixel-ratio switch
                page.wait_for_selector("canvas", timeout=60_000)
                page.get_by_text("tracking error").first.wait_for(timeout=60_000)
                pages.append(page)
            time.sleep(3.0)  # every tab connected and drawing
            load0 = os.getloadavg()[0]
            start = [(p.evaluate("window.__frames"), time.monotonic()) for p in pages]
            time.sleep(seconds)
            end = [(p.evaluate("window.__frames"), time.monotonic()) for p in pages]
            load1 = os.getloadavg()[0]
        finally:
            browser.close()
    rates = [(f1 - f0) / (t1 - t0) for (f0, t0), (f1, t1) in zip(start, end, strict=True)]
    return (
        f"{tabs} tab(s), {controller}, {seconds:g} s: frames/s per tab "
        + ", ".join(f"{r:.1f}" for r in rates)
        + f"; 1-minute load average {load0:.1f} at the start, {load1:.1f} at the end, on "
        f"{os.cpu_count()} cores"
    )


def main() -> None:
    from fmu.select import resolve_fmu

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabs", type=int, default=2, help="pages open at once (default 2)")
    parser.add_argument("--seconds", type=float, default=10.0, help="measured span, wall s")
    parser.add_argument("--fmu", default="python", help="python, native or an FMU file")
    parser.add_argument("--controller", default="fsmc-eso", choices=CONTROLLER_NAMES)
    parser.add_argument("--frame-rate", type=float, default=None,
                        help="3D pose updates per s (default: DashboardConfig's)")
    parser.add_argument("--plot-rate", type=float, default=None,
                        help="trace updates per s (default: DashboardConfig's)")
    parser.add_argument("--pixel-ratio", type=float, default=None,
                        help="3D canvas pixels per CSS pixel (default viser's)")  # fmt: skip
    args = parser.parse_args()
    rates = {k: v for k, v in (("frame_rate", args.frame_rate), ("plot_rate", args.plot_rate),
                               ("pixel_ratio", args.pixel_ratio)) if v is not None}  # fmt: skip
    report = measure(resolve_fmu(args.fmu), args.controller, args.tabs, args.seconds, rates)
    print(report + "".join(f"; {k} {v:g}" for k, v in rates.items()), flush=True)


if __name__ == "__main__":
    main()
