"""The CSPS app served by Voilà, driven in headless Chromium (Debian's package) through Playwright.

The readouts must show what the session API computes for the same settings, a bad plant string its
message, and no request may leave the machine. Without Chromium or Playwright the test skips, except
under CI=true, where it must run. Screenshots of a failing run are kept in test-artifacts/.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import pytest

from deadtime.csps import Session

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACTS = ROOT / "test-artifacts"


def _requirements():
    missing = []
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright package")
    try:
        import voila  # noqa: F401
    except ImportError:
        missing.append("voila")
    if not Path(CHROMIUM).exists():
        missing.append("chromium (apt-get install chromium)")
    return missing


MISSING = _requirements()
if MISSING and os.environ.get("CI") != "true":
    pytest.skip(f"browser test skipped: no {', '.join(MISSING)}", allow_module_level=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    assert not MISSING, f"CI=true but missing: {', '.join(MISSING)}"
    port = _free_port()
    proc = subprocess.Popen([sys.executable, str(ROOT / "apps" / "serve.py"), "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        for _ in range(300):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                time.sleep(0.1)
        else:
            raise RuntimeError("voila did not start")
        yield f"http://127.0.0.1:{port}/"
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def _readout(page, name: str) -> str:
    return page.locator(f".csps-{name}").first.inner_text().strip()


def _wait_for(page, name: str, expected: str, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    text = ""
    while time.monotonic() < deadline:
        text = _readout(page, name)
        if text == expected:
            return text
        time.sleep(0.1)
    raise AssertionError(f"{name} shows {text!r}, expected {expected!r}")


def _fill(page, key: str, value: str) -> None:
    box = page.locator(f".csps-field-{key.replace('.', '-')} input").first
    box.fill(value)
    box.press("Enter")


def test_the_app_shows_what_the_session_computes_and_nothing_leaves_the_machine(server):
    from playwright.sync_api import sync_playwright

    outside: list[str] = []
    errors: list[str] = []
    expected = Session.example("boiler")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1400, "height": 1000})

        def route(r):
            host = urlparse(r.request.url).hostname
            if r.request.url.startswith(("data:", "blob:")) or host in ("127.0.0.1", "localhost"):
                r.continue_()
            else:
                outside.append(r.request.url)
                r.abort()

        page.route("**/*", route)
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        try:
            page.goto(server, timeout=120_000)
            page.wait_for_selector(".csps-J", timeout=120_000)

            def check(name):
                run = expected.run()
                d = run.indices()
                _wait_for(page, "J", format(d["J"], ".4g"))
                _wait_for(page, "Ms", format(d["Ms"], ".3g"))
                _wait_for(page, "DM", format(d["DM"], ".3g"))

            check("default")                                           # the boiler, PID T0 = 4
            _fill(page, "controller.T0", "6")
            expected.controller.T0 = 6.0
            check("T0 = 6")
            page.locator(".csps-field-constraints-antiwindup select").first.select_option(label="ER")
            expected.constraints.antiwindup = "ER"
            check("with ER")
            enable = page.locator(".csps-field-constraints-enabled input").first
            enable.click()                                             # constraints off ...
            expected.constraints.enabled = False
            check("no constraints")
            enable.click()                                             # ... and on again
            expected.constraints.enabled = True
            check("constraints on")
            page.locator(".csps-field-controller-family select").first.select_option("FSP")
            expected.controller.family, expected.controller.tuning = "FSP", "T0"
            check("FSP")
            plant = "2*exp(-5.5*s)/(s*(s+1)*(0.5*s+1))"
            _fill(page, "process.plant", plant)
            expected.process.plant = plant
            check("a typed plant")
            _fill(page, "process.plant", "2*exp(-5*s)/(s*(s+1)")
            message = page.locator(".csps-error-process-plant").first
            message.wait_for(state="visible", timeout=30_000)
            deadline = time.monotonic() + 30
            while "parenthes" not in message.inner_text() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert "parenthes" in message.inner_text()
            check("the last good run stays")                           # the readouts did not change
        except BaseException:
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "csps_app_failure.png"), full_page=True)
            raise
        finally:
            browser.close()
    assert outside == [], f"requests left the machine: {outside}"
    assert errors == [], f"page errors: {errors}"
