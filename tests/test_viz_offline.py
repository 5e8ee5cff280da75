"""The viewer is served offline: no connection leaves the machine, a busy port and a public host are said.

The server runs in a subprocess whose ``sitecustomize`` records every host
name it looks up and every address it connects to; after the page has been
fetched, every one of them must be on loopback.
"""

from __future__ import annotations

import ipaddress
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from colony_abm.commands.main import main
from colony_abm.viz import serving

pytest.importorskip("solara")

RECORDER = '''
import json, os, socket
_log = os.environ["COLONY_ABM_NET_LOG"]
def _note(kind, what):
    with open(_log, "a") as f:
        f.write(json.dumps([kind, str(what)]) + "\\n")
_getaddrinfo, _connect, _connect_ex = socket.getaddrinfo, socket.socket.connect, socket.socket.connect_ex
def getaddrinfo(host, *a, **k):
    _note("lookup", host)
    return _getaddrinfo(host, *a, **k)
def connect(self, address):
    _note("connect", address[0] if isinstance(address, tuple) else address)
    return _connect(self, address)
def connect_ex(self, address):
    _note("connect", address[0] if isinstance(address, tuple) else address)
    return _connect_ex(self, address)
socket.getaddrinfo, socket.socket.connect, socket.socket.connect_ex = getaddrinfo, connect, connect_ex
'''


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def local(what: str) -> bool:
    if what in ("localhost", "None", "") or what.startswith("/"):  # unix sockets are local too
        return True
    try:
        return ipaddress.ip_address(what).is_loopback or ipaddress.ip_address(what).is_unspecified
    except ValueError:
        return False


@pytest.mark.slow
def test_the_viewer_opens_no_connection_except_on_loopback(tmp_path):
    (tmp_path / "sitecustomize.py").write_text(RECORDER)
    log = tmp_path / "net.log"
    port = free_port()
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "COLONY_ABM_NET_LOG": str(log)}
    proc = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "viz", "paper", "--port", str(port)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline, page = time.monotonic() + 120, None
        while page is None:
            assert proc.poll() is None, proc.stdout.read().decode()
            assert time.monotonic() < deadline, "the viewer never answered"
            try:
                page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).read()
            except OSError:
                time.sleep(0.5)
        time.sleep(3.0)  # time for a version check or telemetry thread to try its luck
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
    assert page
    seen = [json.loads(line) for line in log.read_text().splitlines()]
    outward = [entry for entry in seen if not local(entry[1])]
    assert not outward, f"the viewer reached beyond loopback: {outward}"


def test_starting_it_turns_solaras_version_check_and_telemetry_off(monkeypatch):
    launched = {}
    monkeypatch.setattr("colony_abm.viz.serving.serve", lambda argv: launched.update(argv=argv) or 0)
    monkeypatch.delenv("SOLARA_TELEMETRY_MIXPANEL_ENABLE", raising=False)
    monkeypatch.delenv("SOLARA_CHECK_HOOKS", raising=False)
    monkeypatch.setenv("PYTHONWARNINGS", "error::DeprecationWarning")
    assert main(["viz", "paper", "--port", str(free_port())]) == 0
    assert "--no-check-version" in launched["argv"]
    assert os.environ["SOLARA_TELEMETRY_MIXPANEL_ENABLE"] == "False"
    # and quiet: no check of Mesa's hooks, no cookie warning on each page load; the user's filters kept
    assert os.environ["SOLARA_CHECK_HOOKS"] == "off"
    assert os.environ["PYTHONWARNINGS"] == (
        "error::DeprecationWarning,ignore:Cookies with samesite=none require https:UserWarning")


def test_a_port_in_use_is_one_line_and_exit_2_before_solara_starts(capsys, monkeypatch):
    monkeypatch.setattr("colony_abm.viz.serving.serve", lambda *a: pytest.fail("solara was started"))
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["viz", "paper", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err == f"colony-abm: error: --port: {port} is in use on 127.0.0.1 (choose another with --port)\n"


def test_a_host_beyond_loopback_is_warned_about(capsys, monkeypatch):
    monkeypatch.setattr("colony_abm.viz.serving.serve", lambda argv: 0)
    assert main(["viz", "paper", "--host", "0.0.0.0", "--port", str(free_port())]) == 0
    assert "warning: --host 0.0.0.0" in capsys.readouterr().err
    assert serving.is_loopback("127.0.0.2") and serving.is_loopback("::1") and serving.is_loopback("localhost")
    assert not serving.is_loopback("0.0.0.0") and not serving.is_loopback("192.0.2.1")
