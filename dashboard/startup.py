"""Checks made before the dashboard's server starts: the FMU it will run, who can reach it.

Each returns the one line to print (or None): the command refuses an unreadable FMU
(exit 2) and warns about an address other machines can reach; a busy port is refused by
:class:`dashboard.app.Dashboard` itself (:class:`PortBusyError`).
"""

from __future__ import annotations

import ipaddress
from pathlib import Path


class PortBusyError(OSError):
    """The port asked for is taken (the dashboard does not move to another one)."""


def fmu_problem(path: Path) -> str | None:
    """Why ``path`` cannot be run as the plant FMU (one line), or None if fmpy reads its
    model description."""
    from fmpy import read_model_description

    try:
        read_model_description(str(path))
    except Exception as exc:  # fmpy raises zipfile, XML and KeyError alike
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return f"{path} is not a readable FMU ({type(exc).__name__}: {reason})"
    return None


def is_loopback(host: str) -> bool:
    """True if ``host`` (a name or an address) only listens on this machine."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to any interface


def exposure_warning(host: str, port: int) -> str | None:
    """One line for a non-loopback ``host``: who can reach the dashboard, that it has no
    authentication, and the safe way (an SSH tunnel); None for a loopback address."""
    if is_loopback(host):
        return None
    anyone = (
        "every network of this machine" if host in ("0.0.0.0", "::", "") else f"address {host}"
    )
    return (
        f"warning: --host {host}: anyone who can reach port {port} on {anyone} can watch "
        "and steer this run; the dashboard has no authentication. To use it from another "
        f"machine, keep --host 127.0.0.1 and tunnel: ssh -L {port}:127.0.0.1:{port} "
        f"USER@THIS-MACHINE, then open http://127.0.0.1:{port}"
    )
