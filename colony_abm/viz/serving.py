"""Serving the live page offline and on purpose.

solara is started with its version check off (``--no-check-version``: it
would ask the package index whether a newer solara exists) and its telemetry
off (:data:`OFFLINE_ENV`: it would report usage to Mixpanel and look up the
server's public address), so the page is served with no connection leaving
the machine, and quiet (:func:`quiet_env`). The port is checked free before solara starts, and a host that
is not loopback is warned about: the page has no authentication.

solara runs as a child process (:func:`serve`), not in place of the command,
so the command keeps its exit contract whatever serves the page: Ctrl-C or
SIGTERM stops the server and ends the command with one line and 130 or 143
(solara's own "Aborted." and the server's shutdown lines are not shown).
"""

from __future__ import annotations

import errno
import ipaddress
import socket
import subprocess
import sys
import threading
from typing import IO

from colony_abm.errors import ScenarioError

OFFLINE_ENV = {"SOLARA_TELEMETRY_MIXPANEL_ENABLE": "False"}  # solara.server.settings.Telemetry
# Quiet in the terminal: solara's check of Mesa's hooks (a warning about Mesa's code, on every
# start), and its cookie warning (11 lines per page load served over http on 127.0.0.1, where the
# lax cookie it falls back to is what a local page needs).
QUIET_ENV = {"SOLARA_CHECK_HOOKS": "off"}
QUIET_WARNINGS = "ignore:Cookies with samesite=none require https:UserWarning"


def quiet_env(environ: dict[str, str]) -> dict[str, str]:
    """The variables that start solara offline and quiet (the user's own PYTHONWARNINGS are kept)."""
    warnings = ",".join(w for w in (environ.get("PYTHONWARNINGS"), QUIET_WARNINGS) if w)
    return {**OFFLINE_ENV, **QUIET_ENV, "PYTHONWARNINGS": warnings}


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


STOP_SECONDS = 5.0  # a stopped server's grace before it is killed


def serve(command: list[str]) -> int:
    """Run the server ``command`` as a child in its own session; return its exit status.

    The child's output is passed through until a stop. A terminal's Ctrl-C
    reaches only this process (the child has its own session); SIGINT or
    SIGTERM here (raised as :class:`~colony_abm.runtime.interrupts.Interrupted`
    by the command's trap) silences the child's output, terminates it, kills it
    after :data:`STOP_SECONDS`, and is raised again for the command's one line.
    """
    stopping = threading.Event()
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    pumps = [threading.Thread(target=_pump, args=(pipe, out, stopping), daemon=True)
             for pipe, out in ((child.stdout, sys.stdout), (child.stderr, sys.stderr))]
    for pump in pumps:
        pump.start()
    try:
        status = child.wait()
    except BaseException:
        stopping.set()
        child.terminate()
        try:
            child.wait(timeout=STOP_SECONDS)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
        raise
    for pump in pumps:
        pump.join(timeout=1.0)
    return status


def _pump(pipe: IO[bytes] | None, out: IO[str], stopping: threading.Event) -> None:
    """Copy the child's lines to ``out`` until a stop (then read and drop them, so the child never blocks)."""
    if pipe is None:
        return
    for line in pipe:
        if not stopping.is_set():
            out.write(line.decode("utf-8", "replace"))
            out.flush()
