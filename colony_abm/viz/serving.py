"""Serving the live page offline and on purpose.

solara is started with its version check off (``--no-check-version``: it
would ask the package index whether a newer solara exists) and its telemetry
off (:data:`OFFLINE_ENV`: it would report usage to Mixpanel and look up the
server's public address), so the page is served with no connection leaving
the machine. The port is checked free before solara starts, and a host that
is not loopback is warned about: the page has no authentication.
"""

from __future__ import annotations

import errno
import ipaddress
import socket

from colony_abm.errors import ScenarioError

OFFLINE_ENV = {"SOLARA_TELEMETRY_MIXPANEL_ENABLE": "False"}  # solara.server.settings.Telemetry


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_port_free(host: str, port: int) -> None:
    """Refuse (one line) a port another program listens on, or a host this machine cannot bind."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as exc:
        raise ScenarioError(f"--host: cannot resolve {host!r} ({exc})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ScenarioError(f"--port: {port} is in use on {host} (choose another with --port)") from None
            raise ScenarioError(f"--host: cannot listen on {host}:{port} ({exc.strerror})") from None
