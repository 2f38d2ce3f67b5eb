"""Live viser dashboard of the co-simulated arm."""

from __future__ import annotations

import hashlib
from pathlib import Path


def code_digest() -> str:
    """SHA-256 (hex) of the dashboard's code: every ``dashboard/*.py`` by name, in name
    order. ``docs/dashboard.png.sha256`` records the digest the screenshot was taken
    from (``scripts/dashboard_screenshot.py``); contents, not file times, since a clone
    resets the times."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes().replace(b"\r\n", b"\n") + b"\0")
    return h.hexdigest()
