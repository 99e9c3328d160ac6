"""The reproduction's report.html in a real browser: headless Chromium (Debian
``chromium`` + ``chromium-driver``) driven through selenium.  A screenshot is taken,
every ``<img>`` must have loaded (naturalWidth > 0) and the page must log no console
error.  Skips (with the reason) only where Chromium is missing and ``CI`` is unset."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.slow

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)
DRIVER = shutil.which("chromedriver")


def _missing(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason}; CI is set, so the browser test must run (scripts/ci-services.sh installs it)")
    print(f"skipping browser test: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if CHROMIUM is None or DRIVER is None:
        _missing("Chromium or chromedriver not found (Debian packages chromium, chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _missing("selenium is not installed (pip install -e '.[test]')")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tmp_path_factory.mktemp("chromium-profile")
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1280,2000"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=DRIVER), options=opts)
    driver.set_page_load_timeout(120)
    yield driver
    driver.quit()


def _console_errors(driver) -> list[dict]:
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]


def test_console_errors_are_seen(browser):
    # the check below can fail: a page that logs an error is caught
    browser.get("data:text/html,<script>console.error('deliberate')</script><p>x</p>")
    errors = _console_errors(browser)
    assert any("deliberate" in e["message"] for e in errors)


def test_report_loads_in_chromium(browser, reproduction_dir, tmp_path):
    from selenium.webdriver.support.ui import WebDriverWait

    browser.get_log("browser")  # drop what earlier pages logged
    browser.get((reproduction_dir / "report.html").as_uri())
    WebDriverWait(browser, 60).until(lambda d: d.execute_script(
        "return document.readyState === 'complete' && Array.from(document.images).every(i => i.complete)"))
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.alt, i.naturalWidth, i.naturalHeight])")
    assert len(images) >= 20
    broken = [alt for alt, w, h in images if not (w > 0 and h > 0)]
    assert broken == []
    assert browser.execute_script("return document.querySelectorAll('table').length") >= 5
    shot = tmp_path / "report.png"
    assert browser.save_screenshot(str(shot))
    with Image.open(shot) as im:
        assert im.width >= 800 and im.height >= 600
        assert len(np.unique(np.asarray(im.convert("L")))) > 10  # something was rendered
    assert _console_errors(browser) == []
