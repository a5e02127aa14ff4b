"""The console page in a real headless Chromium (the OS package, driven by selenium through
``/usr/bin/chromedriver``: nothing is downloaded). Screenshots go to ``$GRAMMPS_ARTIFACTS``
(default: the test's temporary folder).

Without Chromium the tests are skipped, unless ``CI`` is set (``.ci/run`` sets it): then they
must run.
"""

from __future__ import annotations

import base64
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _live import cli_message, start_live, stop_live

CHROMIUM, DRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
_missing = not (CHROMIUM.exists() and DRIVER.exists())
if _missing and not os.environ.get("CI"):
    pytest.skip(
        "no Chromium: apt-get install -y chromium chromium-driver (the browser tests run "
        "when /usr/bin/chromium and /usr/bin/chromedriver exist; with CI set they must)",
        allow_module_level=True,
    )

if not os.environ.get("CI"):
    pytest.importorskip("selenium", reason="selenium is in the test extra")
from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1400,1000",
)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    profile = tempfile.mkdtemp(prefix="grammps-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for f in FLAGS:
        opts.add_argument(f)
    opts.add_argument(f"--user-data-dir={profile}")
    drv = webdriver.Chrome(service=Service(str(DRIVER)), options=opts)
    try:
        yield drv
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture
def artifacts(tmp_path: Path) -> Path:
    env = os.environ.get("GRAMMPS_ARTIFACTS")
    where = Path(env) if env else tmp_path
    where.mkdir(parents=True, exist_ok=True)
    return where


def wait(drv: Any, check: Any, timeout: float = 20.0) -> Any:
    return WebDriverWait(drv, timeout, poll_frequency=0.05).until(lambda d: check(d))


def page_state(drv: Any) -> dict[str, Any] | None:
    st: dict[str, Any] | None = drv.execute_script("return window.grammps.state();")
    return st if st and st.get("robots") else None


def routes_shown(drv: Any) -> dict[str, str]:
    rows = drv.find_elements(By.CSS_SELECTOR, "#robots tbody tr")
    return {
        r.get_attribute("data-robot"): r.find_element(By.CSS_SELECTOR, ".route").text for r in rows
    }


def test_it_loads_robots_move_and_goals_get_reached(browser: Any, artifacts: Path) -> None:
    live = start_live(10.0)
    try:
        browser.get(live.url)
        wait(browser, page_state)
        assert browser.title == "grammps console"
        first = page_state(browser)
        assert first is not None
        wait(browser, lambda d: d.find_elements(By.CSS_SELECTOR, "#robots tbody tr"))
        assert len(browser.find_elements(By.CSS_SELECTOR, "#goals [data-goal]")) == 18
        browser.save_screenshot(str(artifacts / "console-start.png"))

        def moved(d: Any) -> bool:
            st = page_state(d)
            return st is not None and any(
                st["robots"][r]["pose"] != first["robots"][r]["pose"] for r in first["robots"]
            )

        wait(browser, moved)
        wait(
            browser,
            lambda d: d.find_elements(By.CSS_SELECTOR, '#goals [data-state="reached"]'),
        )
        n0 = browser.execute_script("return window.grammps.updates();")
        time.sleep(1.0)
        n1 = browser.execute_script("return window.grammps.updates();")
        assert n1 - n0 >= 3  # updates keep coming (their rate: benchmarks/bench_console.py)
        assert browser.find_elements(By.CSS_SELECTOR, "#log li")
        browser.save_screenshot(str(artifacts / "console-running.png"))
    finally:
        stop_live(live)


def test_amendments_from_the_editor(browser: Any, artifacts: Path) -> None:
    live = start_live(10.0)
    try:
        browser.get(live.url)
        wait(browser, page_state)
        browser.find_element(By.ID, "pause").click()
        wait(browser, lambda d: (page_state(d) or {}).get("paused"))
        wait(browser, lambda d: d.find_element(By.ID, "status").text == "paused")
        browser.find_element(By.CSS_SELECTOR, "#editor summary").click()
        box = browser.find_element(By.ID, "mission")
        st = live.get("/api/state")
        assert box.get_attribute("value") == st["mission"]
        before = routes_shown(browser)

        # a typo: the command line's message, caret and all, under the text; nothing changes
        typo = st["mission"].replace("G18)", "G18 &)")
        box.clear()
        box.send_keys(typo)
        browser.find_element(By.ID, "apply").click()
        err = wait(browser, lambda d: d.find_element(By.ID, "error").is_displayed() and d)
        shown = err.find_element(By.ID, "error").get_attribute("textContent")
        assert shown == cli_message(typo) and "^" in shown
        browser.save_screenshot(str(artifacts / "console-typo.png"))
        assert live.get("/api/state")["mission"] == st["mission"]
        assert routes_shown(browser) == before
        assert box.get_attribute("value") == typo  # the operator's text is kept to fix

        # a valid amendment, with a goal placed by a click on the map
        canvas = browser.find_element(By.ID, "map")
        w = canvas.rect["width"]  # 50 m square world: 10.5 m, 6 m is by G1, clear of rocks
        browser.execute_script(
            "const c = arguments[0], r = c.getBoundingClientRect();"
            "c.dispatchEvent(new MouseEvent('click', {clientX: r.left + arguments[1],"
            " clientY: r.top + arguments[2], bubbles: true}));",
            canvas,
            10.5 / 50 * w,
            (1 - 6.0 / 50) * w,
        )
        wait(browser, lambda d: "N1 at" in d.find_element(By.ID, "newgoals").text)
        box.clear()
        box.send_keys("R1(N1 -> G4) & R5(G18)")
        browser.find_element(By.ID, "apply").click()
        wait(browser, lambda d: d.find_element(By.ID, "result").text.startswith("applied"))
        wait(browser, lambda d: routes_shown(d)["R1"] == "N1 → G4")
        assert not browser.find_element(By.ID, "error").is_displayed()
        st = live.get("/api/state")
        assert st["mission"] == "R1(N1 -> G4) & R5(G18)"
        x, y = st["goals"]["N1"]["position"]
        assert abs(x - 10.5) < 0.3 and abs(y - 6.0) < 0.3
        assert routes_shown(browser) != before
        browser.find_element(By.ID, "pause").click()  # resume
        wait(browser, lambda d: d.find_element(By.ID, "status").text == "running")
        wait(browser, lambda d: (page_state(d) or {"time": 0})["time"] > st["time"] + 1)
        browser.save_screenshot(str(artifacts / "console-amended.png"))
    finally:
        stop_live(live)


def test_unreachable_notice_opens_the_editor_and_fail_button(browser: Any, artifacts: Path) -> None:
    live = start_live(10.0)
    try:
        browser.get(live.url)
        wait(browser, page_state)
        live.wait_for(lambda s: s["time"] > 3)
        live.post("/api/pause")
        m = live.get("/api/map")
        bits = np.unpackbits(np.frombuffer(base64.b64decode(m["obstacles"]), dtype=np.uint8))
        cells = bits[: m["rows"] * m["cols"]].reshape(m["rows"], m["cols"])
        i, j = np.argwhere(cells)[len(np.argwhere(cells)) // 2]
        res = m["resolution"]
        inside = [m["origin"][0] + (j + 0.5) * res, m["origin"][1] + (i + 0.5) * res]
        status, body = live.post(
            "/api/amend",
            {"mission": "R1(G1) & R2(NX)", "goals": [{"name": "NX", "position": inside}]},
        )
        assert status == 200 and body["unreachable"] == ["NX"], body
        wait(browser, lambda d: d.find_element(By.ID, "notice").is_displayed())
        assert "NX" in browser.find_element(By.ID, "notice-goals").text
        assert browser.find_element(By.ID, "editor").get_attribute("open") is not None
        browser.save_screenshot(str(artifacts / "console-unreachable.png"))
        button = browser.find_element(By.CSS_SELECTOR, 'button.fail[data-robot="R3"]')
        button.click()
        wait(
            browser,
            lambda d: d.find_element(By.CSS_SELECTOR, '[data-robot="R3"] .state').text == "failed",
        )
        assert "R3" in live.get("/api/state")["failed"]
    finally:
        stop_live(live)
