"""`teleop-rt dashboard` in a real browser: Debian's headless Chromium driven by Selenium
(chromedriver from the same package, so the two always match and nothing is downloaded).

Starts the virtual rig (`teleop-rt --duration ...`, zenoh on a free loopback port) with a drive
silenced after a few seconds (`--inject silence:12@T`: the rig faults, feedback lost), and
`teleop-rt dashboard` on a port of its own choosing (port 0, read from its first line). The page
must load without a JavaScript error, show the state, update its numbers, plot, draw both arms
(the tip drawn from the URDF models near the pose the rig publishes), then show the fault. The
screenshot is left in `<target>/dashboard/dashboard.png`, for CI to keep. Without Chromium
(scripts/setup.sh installs it) the test fails, it does not skip.
"""

import math
import os
import pathlib
import re
import shutil
import subprocess
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

from test_rt_telemetry import binary, free_port

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
# Long enough to see the rig enabled, then the fault.
RIG_S = 30
FAULT_AT_S = 14


def browser(profile: str):
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    # Root on a closed network: no sandbox, nothing fetched in the background.
    for flag in ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1500,1000"]:
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def wait_for(what, check, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = check()
        if got:
            return got
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def started(cmd):
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_dashboard_shows_a_running_rig_and_its_fault():
    exe = str(binary())
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    rig = started([exe, "--duration", str(RIG_S), "--listen", endpoint, "--quiet",
                   "--inject", f"silence:12@{FAULT_AT_S}"])
    # No --duration: it serves until the test has done with the page.
    dash = started([exe, "dashboard", "--connect", endpoint, "--http", "127.0.0.1:0"])
    profile = tempfile.mkdtemp(prefix="teleop-dashboard-")
    driver = None
    try:
        first = dash.stdout.readline()
        url = re.search(r"http://\S+/", first)
        assert url, first
        driver = browser(profile)
        driver.get(url.group(0))
        js = driver.execute_script

        wait_for("the state", lambda: driver.find_element("id", "state").text == "enabled", timeout=40)
        assert "live: teleop/" in driver.find_element("id", "link").text
        assert driver.find_element("id", "rig").text == "rig sim"

        # The numbers move: a second apart, err.pos as shown or an arm drawn elsewhere (from its
        # joint angles); the scripted operator may hold the stick still for a while.
        read = """return [window.dashboard.updates, document.getElementById('err-pos').textContent,
                          window.dashboard.tips.master, window.dashboard.tips.slave]"""
        before = js(read)
        time.sleep(1.0)
        after = js(read)
        assert after[0] > before[0] + 5, (before, after)
        assert after[1:] != before[1:], (before, after)
        assert re.fullmatch(r"\d+\.\d\d mm", after[1]), after[1]

        plots = js("return Object.fromEntries(Object.entries(window.dashboard.plots).map(([k, p]) => [k, p.points]))")
        assert set(plots) == {"position", "error", "force", "torque"}, plots
        assert all(n > 10 for n in plots.values()), plots

        # Both arms, every link drawn: a polyline through base, joints and tool in each view.
        for view in ["master-top", "master-side", "slave-top", "slave-side"]:
            points = js(f"return document.querySelector('#{view} polyline.link').getAttribute('points')")
            assert len(points.split()) == 8, (view, points)
        # The forward kinematics of the URDF models meets the poses the rig publishes (its own
        # kinematics): the drawing is the model, not a copy of the pose.
        tips = js("""const l = window.dashboard.last;
                     return [window.dashboard.tips.master, l['master/pose'].x,
                             window.dashboard.tips.slave, l['slave/pose'].x]""")
        for drawn, pose in [(tips[0], tips[1]), (tips[2], tips[3])]:
            assert math.dist(drawn, pose) < 0.01, (drawn, pose)

        # The fault: the state, the latched fault, the list.
        wait_for("the fault", lambda: driver.find_element("id", "state").text == "fault", timeout=FAULT_AT_S + 20)
        fault = driver.find_element("id", "fault")
        assert "feedback_lost" in fault.text or "node 12" in fault.text, fault.text
        assert "fault" in fault.get_attribute("class")
        assert driver.find_elements("css selector", "#faults li"), "the fault listed"

        severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not severe, severe
    finally:
        # The page as it was at the end (the fault shown, or where a failure left it).
        if driver is not None:
            shots = TARGET / "dashboard"
            shots.mkdir(parents=True, exist_ok=True)
            driver.save_screenshot(str(shots / "dashboard.png"))
            driver.quit()
        for name, p in (("rig", rig), ("dashboard", dash)):
            p.terminate()
            # Shown by pytest when the test fails.
            print(f"{name}:", p.communicate(timeout=20)[0][-3000:])
        shutil.rmtree(profile, ignore_errors=True)
