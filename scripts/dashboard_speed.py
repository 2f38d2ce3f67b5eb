"""How fast the dashboard runs at "as fast as it goes" with a browser watching.

Starts the dashboard in process (the real FMU, the given controller, speed unlimited),
opens it in a headless Chromium (Debian's ``/usr/bin/chromium`` through Playwright, as
the browser tests do), lets it run, and prints the simulated seconds per wall-clock
second over the measured span, the CPU each thread of this process used, and the
machine's load average (the machine may be shared: the rate means little without it).

    .venv/bin/python scripts/dashboard_speed.py [--fmu python|native|PATH]
        [--controller fsmc-eso] [--seconds 10] [--no-browser]
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import threading
import time
from pathlib import Path

from hha_vocabulary import CONTROLLER_NAMES

CHROMIUM = Path("/usr/bin/chromium")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _thread_cpu() -> dict[str, float]:
    """CPU seconds (user + system) of each thread of this process, by thread name."""
    names = {t.native_id: t.name for t in threading.enumerate()}
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = {}
    for tid in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{tid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        name = names.get(int(tid), "other threads")
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def measure(fmu: Path, controller: str, seconds: float, browser: bool) -> str:
    """Run and measure; the report as text."""
    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.settings import DashboardSettings
    from dashboard.sim_thread import SimulationConfig

    cfg = DashboardConfig(
        port=_free_port(), simulation=SimulationConfig(fmu_path=fmu),
        initial=DashboardSettings(controller=controller, speed=math.inf),
    )  # fmt: skip
    with Dashboard(cfg) as dash, _Browser(dash.url if browser else None):
        time.sleep(2.0)  # the page loaded, the first frames drawn
        cpu0, wall0, rows0 = _thread_cpu(), time.monotonic(), dash.sim.history.count
        time.sleep(seconds)
        cpu1, wall1, rows1 = _thread_cpu(), time.monotonic(), dash.sim.history.count
    span = wall1 - wall0
    simulated = (rows1 - rows0) * cfg.simulation.step
    lines = [
        f"{controller}, browser {'attached' if browser else 'none'}: {simulated / span:.1f}x "
        f"real time ({simulated:.1f} simulated s in {span:.1f} s); load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores",
    ]
    for name in sorted(cpu1, key=lambda k: cpu0.get(k, 0.0) - cpu1[k]):
        used = (cpu1[name] - cpu0.get(name, 0.0)) / span
        if used >= 0.005:
            lines.append(f"  {name:<24} {100 * used:5.1f} % of a core")
    return "\n".join(lines)


class _Browser:
    """A headless Chromium on ``url`` for the ``with`` block (nothing if url is None)."""

    def __init__(self, url: str | None) -> None:
        self.url = url

    def __enter__(self) -> _Browser:
        if self.url is None:
            return self
        from playwright.sync_api import sync_playwright

        from dashboard.page_script import SETTLED

        self._pw = sync_playwright().start()
        self._browser = self._pw.chromium.launch(
            executable_path=str(CHROMIUM), args=["--headless", "--no-sandbox", "--disable-gpu"]
        )
        page = self._browser.new_context(viewport={"width": 1600, "height": 1000}).new_page()
        page.goto(self.url)
        page.wait_for_function(SETTLED, timeout=60_000)  # after its pixel-ratio switch
        page.wait_for_selector("canvas", timeout=30_000)
        return self

    def __exit__(self, *_exc: object) -> None:
        if self.url is not None:
            try:
                self._browser.close()
            finally:
                self._pw.stop()


def main() -> None:
    from fmu.select import resolve_fmu

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default="python", help="python, native or an FMU file")
    parser.add_argument("--controller", default="fsmc-eso", choices=CONTROLLER_NAMES)
    parser.add_argument("--seconds", type=float, default=10.0, help="measured span, wall s")
    parser.add_argument("--no-browser", action="store_true", help="measure without a browser")
    args = parser.parse_args()
    print(measure(resolve_fmu(args.fmu), args.controller, args.seconds, not args.no_browser))


if __name__ == "__main__":
    main()
