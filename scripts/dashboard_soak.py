"""Soak check of the dashboard: open and close browser tabs for a long time, watch memory.

Starts the dashboard in this process (real FMU, default settings, real-time pacing),
then repeatedly opens a tab in headless Chromium, waits until it shows the running
simulation, keeps it open for ``--hold`` s and closes it. After every cycle it prints
this process's resident memory (RSS, from /proc), its thread count and the number of
connected viser clients; at the end the RSS growth over the second half of the run.

Usage (needs Debian's chromium and the playwright package)::

    .venv/bin/python scripts/dashboard_soak.py --cycles 60 --hold 3
"""

from __future__ import annotations

import argparse
import socket
import threading
import time
from pathlib import Path

CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def rss_mib() -> float:
    """Resident set size of this process, MiB (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def free_port() -> int:
    """A TCP port that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=60, help="tabs to open and close")
    parser.add_argument("--hold", type=float, default=3.0, help="seconds each tab stays open")
    parser.add_argument("--chromium", default="/usr/bin/chromium", help="browser executable")
    args = parser.parse_args()
    if args.cycles < 4 or args.hold <= 0:
        parser.error("--cycles must be >= 4 and --hold > 0")

    from playwright.sync_api import sync_playwright

    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.page_script import SETTLED
    from dashboard.sim_thread import SimulationConfig
    from fmu.select import resolve_fmu

    samples: list[tuple[int, float]] = []
    t_start = time.monotonic()
    config = DashboardConfig(
        port=free_port(), simulation=SimulationConfig(fmu_path=resolve_fmu("python"))
    )
    with Dashboard(config) as dash, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS)
        time.sleep(3.0)  # let the first analysis and the FMU start settle
        print(f"start: RSS {rss_mib():.1f} MiB, {threading.active_count()} threads", flush=True)
        for cycle in range(1, args.cycles + 1):
            context = browser.new_context(viewport={"width": 1280, "height": 800})
            page = context.new_page()
            page.goto(dash.url)
            page.wait_for_function(SETTLED, timeout=60000)  # after its pixel-ratio switch
            page.wait_for_selector("canvas", timeout=60000)
            page.get_by_text("tracking error").first.wait_for(timeout=60000)
            time.sleep(args.hold)
            context.close()
            deadline = time.monotonic() + 10.0
            while dash.server.get_clients() and time.monotonic() < deadline:
                time.sleep(0.1)
            rss = rss_mib()
            samples.append((cycle, rss))
            status = dash.store.status()
            print(
                f"cycle {cycle:3d}/{args.cycles}: RSS {rss:7.1f} MiB, "
                f"{threading.active_count()} threads, {len(dash.server.get_clients())} clients, "
                f"sim t = {status.time:8.2f} s ({status.state.value}), "
                f"wall {time.monotonic() - t_start:6.0f} s",
                flush=True,
            )
        browser.close()
    slope, n = second_half_trend(samples)
    print(
        f"RSS first {samples[0][1]:.1f} MiB, last {samples[-1][1]:.1f} MiB, "
        f"max {max(r for _, r in samples):.1f} MiB; second-half trend {slope * 1024:+.1f} KiB "
        f"per tab cycle over {n} cycles; {time.monotonic() - t_start:.0f} s in all"
    )
    return 0


def second_half_trend(samples: list[tuple[int, float]]) -> tuple[float, int]:
    """The least-squares slope of RSS (MiB per tab cycle) over the second half of the
    (cycle, RSS MiB) samples, and how many samples that half holds."""
    half = samples[len(samples) // 2 :]
    n = len(half)
    mean_c = sum(c for c, _ in half) / n
    mean_r = sum(r for _, r in half) / n
    slope = sum((c - mean_c) * (r - mean_r) for c, r in half) / sum(
        (c - mean_c) ** 2 for c, _ in half
    )
    return slope, n


if __name__ == "__main__":
    raise SystemExit(main())
