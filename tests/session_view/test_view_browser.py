"""The live view in a real browser: headless Chromium (Debian's) opens the page during a short
lock-step session of the real graph and reads what the page shows, which must be what the bag holds;
and the watched graph still learns exactly what the in-process closed loop learns.

The browser comes from ``scripts/setup_browser.sh`` (called by ./run_tests.sh; Debian's
``chromium``), driven by Playwright from PyPI with that executable (never a browser of its own).
Where neither can be had the test skips and says which one is missing.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from rostest_utils import DDS_TIMEOUT, ProcessGroup, params_overlay, wait_until

from gait_common.contract import EPOCH_COST_TOPIC, LANDSCAPE_TOPIC, MODE_TOPIC
from gait_common.topic_layouts import MultiArray, decode_landscape

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
CHROMIUM = os.environ.get("PI2AAN_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
pytestmark = pytest.mark.slow

#: one T bout of 60 s with the graph test's learner (both modes within it), then one PT
PROFILE = dict(bsln_s=20.0, break_s=5.0, training_s=60.0, n_training=1, pt_delays_s=[5.0], pt_s=10.0, ramp_s=5.0,
               bsln_window_s=10.0, pt_window_s=8.0)


def _graph_helpers():
    """tests/graph/test_session_graph.py's start_graph and learner settings (one way to start the graph)."""
    spec = importlib.util.spec_from_file_location("session_graph_helpers", ROOT / "tests/graph/test_session_graph.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def browser():
    """A Playwright browser context on Debian's Chromium, or a skip saying why there is none."""
    try:
        from playwright.sync_api import Error, sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed in .venv (requirements.txt)")
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"no browser: {CHROMIUM} is missing (scripts/setup_browser.sh installs Debian's chromium with "
                    "apt-get, which needs root and the Debian archive; see its log .venv.browser.log)")
    profile = tempfile.mkdtemp(prefix="pi2aan-chromium-")
    with sync_playwright() as p:
        try:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True,
                                                       args=CHROMIUM_ARGS, viewport={"width": 1400, "height": 1150})
        except Error as exc:
            pytest.skip(f"{CHROMIUM} does not start under Playwright: {str(exc).splitlines()[0]}")
        try:
            yield ctx
        finally:
            ctx.close()
            shutil.rmtree(profile, ignore_errors=True)


def page_counts(page) -> dict:
    """What the page's own BokehJS documents hold now (the data the plots draw)."""
    return page.evaluate("""() => {
        const doc = Bokeh.documents[0];
        const data = (n) => doc.get_model_by_name(n).data;
        return {J: Array.from(data('cost').J), centers: Array.from(data('centers').g),
                curve: data('landscape').g.length, ankle: Array.from(data('ankle').theta_d),
                torque: data('torque').tau.length};
    }""")


def test_the_page_shows_the_running_session_as_the_bag_records_it(tmp_path, browser):
    graph = _graph_helpers()
    view_group, group = ProcessGroup(), ProcessGroup()
    try:
        # the view first (port 0: any free one; its URL is its first line), then the graph as the graph test starts it
        learner = params_overlay(tmp_path / "learner.yaml", {"pi2aan_learner": graph.LEARNER})
        overlay = params_overlay(tmp_path / "view.yaml", {"session_view": {
            "port": 0, "learner_params": f"{CONFIG / 'pi2aan.yaml'},{learner}"}})
        view = view_group.start("session_view", "--ros-args", "--params-file", str(CONFIG / "view.yaml"),
                                "--params-file", str(overlay), log_dir=tmp_path / "logs")
        wait_until(lambda: "live view at" in view_group.output(view) or view.poll() is not None, DDS_TIMEOUT,
                   "session_view to print its URL")
        url = re.search(r"live view at (http://\S+)", view_group.output(view))
        assert url, view_group.output(view)
        started = graph.start_graph(tmp_path, PROFILE, group)
        page = browser.new_page()
        page.goto(url.group(1))
        page.wait_for_function("() => window.Bokeh !== undefined && Bokeh.documents.length > 0",
                               timeout=DDS_TIMEOUT * 1000)
        # live: J points appear while the session runs (the first evaluation of T-1)
        wait_until(lambda: len(page_counts(page)["J"]) > 0 or started["session_manager"].poll() is not None,
                   900, "a J point on the page")
        assert started["session_manager"].poll() is None, "the session ended before the page showed a J point"
        assert page.locator("#bout").inner_text() == "T-1"
        if os.environ.get("PI2AAN_VIEW_SCREENSHOT"):
            page.screenshot(path=os.environ["PI2AAN_VIEW_SCREENSHOT"], full_page=True)
        assert started["session_manager"].wait(timeout=900) == 0, group.output(started["session_manager"])
        group.stop_all(timeout=15)
        session = graph.read_bag(tmp_path / "bag")
        # watched or not, the graph learns what the in-process closed loop learns, update for update
        graph.PROFILE = PROFILE
        graph.assert_graph_equals_in_process(session, graph.LEARNER, {})
        bag = session["msgs"]
        J = [x.data for _, x in bag[EPOCH_COST_TOPIC]]
        _, g_last = decode_landscape(MultiArray.of(bag[LANDSCAPE_TOPIC][-1][1]))
        modes = [x.data for _, x in bag[MODE_TOPIC]]
        assert J and modes
        # the page catches up with the bag: every J, the last landscape's P values, the last mode
        wait_until(lambda: page_counts(page)["J"] == pytest.approx(J), DDS_TIMEOUT,
                   f"the page's J values to be the bag's {len(J)}")
        shown = page_counts(page)
        assert shown["centers"] == pytest.approx(list(g_last), abs=1e-12) and len(shown["centers"]) == g_last.size
        assert shown["curve"] > g_last.size and shown["torque"] > 0
        assert np.isfinite(np.asarray(shown["ankle"], dtype=float)).any(), "no θ_d(φ̂) drawn"
        wait_until(lambda: page.locator("#mode").inner_text() == modes[-1], DDS_TIMEOUT,
                   f"the mode text to be the bag's last mode {modes[-1]!r}")
        assert page.locator("#bout").inner_text() in ("PT-1", "ended")  # the last sample is just before the end
        assert view.poll() is None, "session_view died"
    finally:
        group.stop_all(timeout=15)
        view_group.stop_all(timeout=15)
