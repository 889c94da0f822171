"""End to end in a real browser: headless Chromium (Debian's chromium and chromium-driver,
installed by scripts/setup.sh) driven by Selenium as a scripted person who answers by a hidden
utility. The run's answers and result must equal the simulated decision maker's with the same
utility and seed. Skipped, with the reason, where the browser, its driver or Selenium is absent.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

from pbmorl.algorithm import PBMORL
from pbmorl.core.decision import SimulatedDM, fuzzy_preference
from pbmorl.core.interface import Budget, RunResult
from pbmorl.interactive.scripted import server_url

webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or DRIVER is None,
    reason="no chromium/chromedriver (scripts/setup.sh installs them with apt where it can)")

TINY_MOPPO = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
              "torch_threads": 1}
CONFIG = {"moppo": TINY_MOPPO, "n_queries": 4, "iterations_per_round": 1}
TASK, SEED, BUDGET = "MO-Swimmer-v2", 5, 6 * 64 * 5
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _browser():
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1200,1000"):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(DRIVER), options=opts)


def _until(pred, timeout=300.0, proc=None):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the server exited with {proc.returncode}: {proc.stdout.read()}")
        value = pred()
        if value:
            return value
        time.sleep(0.1)
    raise TimeoutError("the page never reached the expected state")


def test_a_scripted_person_in_chromium_matches_the_simulated_dm(tmp_path):
    from selenium.webdriver.common.by import By

    util = fuzzy_preference([0.7, 0.3])
    person = SimulatedDM(util)  # the hidden utility, applied to what the page shows
    cmd = [sys.executable, "-m", "pbmorl.interactive", "--task", TASK, "--budget", str(BUDGET),
           "--seed", str(SEED), "--config", json.dumps(CONFIG), "--session", str(tmp_path),
           "--quiet", "--video-size", "96x72", "--video-frames", "12", "--top", "2"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    driver = None
    try:
        url = server_url(str(tmp_path), proc.pid)
        driver = _browser()
        driver.get(url)
        for index in range(4):
            _until(lambda i=index: driver.find_element(By.ID, "question")
                   .get_attribute("data-index") == str(i)
                   and driver.find_element(By.ID, "left-better").is_enabled(), proc=proc)
            F1, F2 = (np.array(json.loads(driver.find_element(By.ID, side).get_attribute(
                "data-f"))) for side in ("left", "right"))
            _until(lambda: [driver.execute_script(  # both rollout videos loaded and shown
                "return arguments[0].complete && arguments[0].naturalWidth", im)
                for im in driver.find_elements(By.CSS_SELECTOR, "#left-video img, "
                                               "#right-video img")] == [96, 96], timeout=30)
            assert driver.find_element(By.ID, "budget").text == "4"
            button = {1: "left-better", -1: "right-better", 0: "indifferent"}[
                int(person.compare(F1, F2))]
            element = driver.find_element(By.ID, button)
            driver.execute_script("arguments[0].click(); arguments[0].click();", element)
        _until(lambda: driver.find_elements(By.CSS_SELECTOR, "#final .final-policy"), proc=proc)
        finals = driver.find_elements(By.CSS_SELECTOR, "#final .final-policy")
        assert 1 <= len(finals) <= 2
        for card in finals:
            assert card.find_element(By.TAG_NAME, "img").get_attribute("src")
            href = card.find_element(By.TAG_NAME, "a").get_attribute("href")
            assert "/files/final/" in href and "token=" in href
            with urllib.request.urlopen(href, timeout=10) as r:  # a downloadable policy file
                with np.load(io.BytesIO(r.read()), allow_pickle=False) as npz:
                    assert json.loads(str(npz["meta"]))["task_id"] == TASK
        assert "done" in driver.find_element(By.ID, "message").text
        driver.find_element(By.ID, "close").click()
        proc.wait(timeout=60)
        assert proc.returncode == 0
    finally:
        if driver is not None:
            driver.quit()
        if proc.poll() is None:
            proc.kill()
    log = [json.loads(x) for x in open(tmp_path / "answers.jsonl").read().splitlines()]
    result = RunResult.load(tmp_path / "result.json")
    direct = PBMORL().run(TASK, Budget(BUDGET), SEED, SimulatedDM(util), CONFIG, progress=False)
    assert [e["answer"] for e in log] == [q["answer"] for q in direct.queries]
    assert result.queries == direct.queries
    np.testing.assert_array_equal(result.ep_objectives, direct.ep_objectives)
