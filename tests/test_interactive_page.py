"""The page (issue #19): the finished page says the run is over and where its results are; the
EP chart has axes titled with the objectives' names and units. Cheap checks of the state and the
served page, then the drawn DOM in headless Chromium (skipped where it is absent); no training."""

from __future__ import annotations

import json
import os
import shutil
import time
import urllib.request
from types import SimpleNamespace

import pytest

from pbmorl.interactive.app import axis_labels, finished_fields, page_info
from pbmorl.interactive.page import PAGE
from pbmorl.interactive.server import SessionState, start_server
from pbmorl.interactive.session import Session

ARGS = {"task": "MO-Swimmer-v2", "budget": 100, "seed": 0, "config": {}}
EP = [[10.0, -3.0], [12.5, -4.0], [14.0, -6.5]]
LEFT, RIGHT = EP[0], EP[2]


def test_axis_titles_are_objective_names_with_units():
    info = page_info("MO-Swimmer-v2", 4, 100, 0)
    assert info["objectives"] == ["speed", "energy"]
    assert info["axes"] == ["speed (Σ m/s)", "energy (Σ reward)"]
    assert page_info("MMSD-v1", 4, 100, 0)["axes"] == ["consumer (return, 0 to 1)",
                                                      "grid (return, 0 to 1)",
                                                      "storage (return, 0 to 1)"]
    assert axis_labels(["f1", "f2"], []) == ["f1", "f2"]


def _finished(session):
    result = SimpleNamespace(queries=[{}] * 4, ep_objectives=EP, train_env_steps=1234)
    return finished_fields(session, result)


def test_the_finished_state_says_where_the_results_are(tmp_path):
    session = Session(tmp_path / "s", ARGS)
    fields = _finished(session)
    assert fields["phase"] == "finished" and fields["question"] is None
    assert fields["done"] == {"answers": 4, "ep": 3, "session": session.root,
                              "result": os.path.join(session.root, "result.json"),
                              "final": os.path.join(session.root, "final") + os.sep}
    assert fields["message"] == (f"done: 4 answers, 3 EP policies; result saved in "
                                 f"{session.root}/result.json")


def test_the_served_page_has_the_finished_notice_and_chart_axes():
    for needle in ('<div id="done" hidden>', "The run is over: no more questions.",
                   "was saved in ", 'id: "ep-xlabel"', 'id: "ep-ylabel"', "info.axes",
                   "rotate(-90)"):
        assert needle in PAGE, needle


@pytest.fixture
def served(tmp_path):
    session = Session(tmp_path / "s", ARGS)
    state = SessionState(session, page_info("MO-Swimmer-v2", 4, 100, 0))
    server, url = start_server(state)
    yield session, state, url
    state.stop()
    server.shutdown()
    server.server_close()


def test_the_served_state_carries_the_axis_titles(served):
    session, state, url = served
    base, token = url.split("/?token=")
    with urllib.request.urlopen(f"{base}/api/state?token={token}", timeout=10) as r:
        info = json.load(r)["info"]
    assert info["axes"] == ["speed (Σ m/s)", "energy (Σ reward)"]


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


def _until(pred, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = pred()
        if value:
            return value
        time.sleep(0.1)
    raise TimeoutError("the page never reached the expected state")


def _settled(read, stale, tries=100):
    """``read()`` once the page holds still: the chart is redrawn as the state is polled, so an
    element found a moment ago can be gone when it is read (more often on a loaded machine);
    such a read is retried."""
    for _ in range(tries):
        try:
            return read()
        except stale:
            time.sleep(0.05)
    return read()


@pytest.mark.skipif(CHROMIUM is None or DRIVER is None, reason="no chromium/chromedriver")
def test_in_chromium_the_chart_has_axes_and_the_finished_page_says_so(served):
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    from selenium.common.exceptions import StaleElementReferenceException as Stale
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By

    session, state, url = served
    side = {"video": None, "policy": None, "note": "no video"}
    state.update(ep=EP)
    state.ask({"index": 0, "left": {"F": LEFT, **side}, "right": {"F": RIGHT, **side}})
    opts = Options()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
        opts.add_argument(arg)
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        driver.get(url)
        def text(css):
            return _settled(lambda: [e.text for e in driver.find_elements(By.CSS_SELECTOR, css)],
                            Stale)

        def by_id(id_, read):
            return _settled(lambda: read(driver.find_element(By.ID, id_)), Stale)

        _until(lambda: text("#ep-xlabel") == ["speed (Σ m/s)"])
        assert text("#ep-ylabel") == ["energy (Σ reward)"]
        assert by_id("ep-ylabel", lambda e: e.get_attribute("transform")).endswith("rotate(-90)")
        assert len(text("#ep line")) == 2 + 2 * 3  # axes, ticks
        assert len(text("#ep .tick-x")) == 3 and len(text("#ep .tick-y")) == 3
        assert len(text("#ep circle")) == 3 + 2
        assert not by_id("done", lambda e: e.is_displayed())
        state.update(final=[], **_finished(session))
        _until(lambda: by_id("done", lambda e: e.is_displayed()))
        done = by_id("done", lambda e: e.text)
        assert by_id("title", lambda e: e.text) == "The run is over"
        assert "The run is over: no more questions." in done
        assert "no more questions will be asked" in done
        assert os.path.join(session.root, "result.json") in done
        assert os.path.join(session.root, "final") + os.sep in done
        assert not by_id("buttons", lambda e: e.is_displayed())
        assert text("#ep-xlabel") == ["speed (Σ m/s)"]  # the final EP keeps its axes
        assert by_id("ep-title", lambda e: e.text) == "Final EP"
    finally:
        driver.quit()
