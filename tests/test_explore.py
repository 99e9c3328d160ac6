"""``neuroadapt explore``: the page's state refuses what the schema refuses (server side),
and the page itself in headless Chromium (the driver of tests/test_report_browser.py):
it loads without console errors, a gain slider and a deadzone slider change the plotted
data and the metrics, the TOML download loads back to the scenario shown, a diverging
setting shows the divergence, and the slider-to-redraw latency is measured and printed
(a benchmark figure, not a timed assertion)."""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

if not os.environ.get("CI"):
    pytest.importorskip("bokeh", reason="the explore extra is not installed (pip install -e '.[test]')")

from neuroadapt.errors import ScenarioError  # noqa: E402
from neuroadapt.faces.explore.session import Explorer, execute  # noqa: E402
from neuroadapt.simulation.scenario.presets import preset  # noqa: E402
from neuroadapt.simulation.scenario.schema import Scenario  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "src"


# ---- server side ------------------------------------------------------------------------
@pytest.fixture
def explorer():
    return Explorer(preset("thesis-2link"))


def test_a_field_outside_the_schema_is_refused_with_its_message(explorer):
    before = explorer.scenario("mlnn")
    problem = explorer.set("controller.not_a_gain", 3.0, law="mlnn")
    assert problem is not None and "controller.not_a_gain" in problem and "unknown field" in problem
    assert "K" in problem  # the schema names the allowed fields
    problem = explorer.set("actuator.deadzone.d_pluss", 0.3)
    assert "did you mean 'd_plus'" in problem
    problem = explorer.set("os.system", "ls")
    assert problem is not None and "not a field of the scenario" in problem
    assert explorer.scenario("mlnn") == before  # nothing changed


def test_a_value_the_schema_refuses_is_refused_with_its_message(explorer):
    before = explorer.scenario("mlnn")
    problem = explorer.set("controller.K", 0.0, law="mlnn")
    assert problem == "field 'controller.K' (controller kind 'mlnn'): must be > 0 (got 0.0)"
    problem = explorer.set("actuator.deadzone.d_plus", -0.2)
    assert "d_plus = -0.2 must be > 0" in problem
    # the schema's own message, word for word
    with pytest.raises(ScenarioError) as err:
        before.with_overrides({"actuator.deadzone.d_plus": -0.2})
    assert problem in str(err.value)
    assert explorer.scenario("mlnn") == before


def test_no_code_and_no_file_of_the_server(explorer):
    assert "runs no code" in explorer.set("controller.kind", "python")
    assert "bundled models" in explorer.set("plant.model", "/etc/hostname")
    assert "reads no file" in explorer.set("reference.kind", "recorded")
    assert "python" not in explorer.kinds
    assert explorer.select(["python"]) is not None
    with pytest.raises(ScenarioError, match="runs no code"):
        Explorer(preset("thesis-2link").with_overrides(
            {"controller.kind": "python", "controller.callable": "os:getcwd"}))


def test_an_accepted_change_is_the_scenario_with_that_field(explorer):
    assert explorer.set("controller.K", 12.5, law="mlnn") is None
    assert explorer.set("actuator.deadzone.d_plus", 0.5) is None
    s = explorer.scenario("mlnn")
    assert s.controller.K == 12.5 and s.actuator.deadzone.d_plus == 0.5
    assert s.simulation.dt == explorer.dt
    assert Scenario.from_dict(s.to_dict()) == s


def test_a_diverging_run_is_a_result_not_an_exception(explorer):
    assert explorer.set("controller.c_w", 60.0, law="mlnn") is None
    runs, _ = execute(explorer.plan())
    run = runs["mlnn"]
    assert not run.ok and run.diverged is not None
    assert "diverged at t =" in str(run.diverged) and run.diverged.t < explorer.scenario("mlnn").simulation.horizon


def test_the_plotted_lines_keep_every_blocks_minimum_and_maximum():
    from neuroadapt.faces.explore.app import minmax_decimate

    rng = np.random.default_rng(3)
    n, buckets = 5001, 97
    t = np.linspace(0.0, 10.0, n)
    y = np.sin(t) + 0.01 * rng.standard_normal(n)
    y[1234] = 7.5  # a spike one sample wide
    y[4321] = -6.0
    td, yd = minmax_decimate(t, y, buckets)
    assert td.size <= 2 * buckets + 2 and np.all(np.diff(td) >= 0)
    assert td[0] == t[0] and td[-1] == t[-1]
    assert 7.5 in yd and -6.0 in yd
    idx = np.searchsorted(t, td)  # every point drawn is a sample, at its own time
    assert np.array_equal(t[idx], td) and np.array_equal(y[idx], yd)
    k = -(-n // buckets)  # blocks of k samples: each block's extremes are drawn
    for start in range(0, n, k):
        block = y[start:start + k]
        inside = yd[(td >= t[start]) & (td <= t[min(start + k, n) - 1])]
        assert block.min() in inside and block.max() in inside
    short = np.arange(10.0)
    assert np.array_equal(minmax_decimate(short, short ** 2, buckets)[1], short ** 2)


# ---- the page in Chromium -------------------------------------------------------------------
CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)
DRIVER = shutil.which("chromedriver")


def _missing(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason}; CI is set, so the browser test must run (scripts/ci-services.sh installs it)")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "neuroadapt", "explore", "thesis-2link", "--port", str(port),
                             "--no-show"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                pytest.fail(f"the server stopped: {proc.stdout.read()}")
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        else:
            pytest.fail("the server did not listen within 120 s")
        yield f"http://127.0.0.1:{port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="module")
def page(server, tmp_path_factory):
    if CHROMIUM is None or DRIVER is None:
        _missing("Chromium or chromedriver not found (Debian packages chromium, chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tmp_path_factory.mktemp("chromium-profile")
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1400,1800"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=DRIVER), options=opts)
    driver.set_page_load_timeout(120)
    driver.set_script_timeout(120)
    driver.get(server)
    _wait_run(driver, 0)
    yield driver
    driver.quit()


def _model(name: str) -> str:
    """JavaScript for the page's model ``name`` (the newest: a rebuilt control may leave its
    old model in the browser's document until it is collected)."""
    return f"[...Bokeh.documents[0]._all_models.values()].filter(m => m.name === {name!r}).at(-1)"


def _run_number(driver) -> int:
    m = re.match(r"run (\d+):", driver.execute_script(f"return {_model('results')}.text") or "")
    return int(m.group(1)) if m else 0


def _wait_run(driver, after: int, timeout: float = 120) -> int:
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, timeout).until(lambda d: d.execute_script(
        "return window.Bokeh !== undefined && Bokeh.documents.length > 0") and _run_number(d) > after)
    return _run_number(driver)


_MOVE = """
const [name, value, done] = arguments;
const byName = (n) => [...Bokeh.documents[0]._all_models.values()].filter(m => m.name === n).at(-1);
const status = byName('results');
const before = status.text;
const t0 = performance.now();
const w = byName(name);
w.value = value;
if ('value_throttled' in w) w.value_throttled = value;
const poll = () => {
  if (status.text !== before && status.text.startsWith('run ')) {
    // the redraw: the patch is applied; wait for the next painted frame
    requestAnimationFrame(() => requestAnimationFrame(() => done([performance.now() - t0, status.text])));
  } else if (performance.now() - t0 > 110000) {
    done([null, status.text]);
  } else setTimeout(poll, 1);
};
poll();
"""


def _move(driver, name: str, value, status: list | None = None) -> float:
    """Move a widget (as a slider release does) and wait for the redraw; the latency in ms
    (the status line, with the run's own wall and CPU time, appended to ``status``)."""
    ms, text = driver.execute_async_script(_MOVE, name, value)
    assert ms is not None, f"no redraw after {name} = {value}: status {text!r}"
    if status is not None:
        status.append(text.split("<div>", 1)[0])  # the status line
    return ms


def _data(driver, kind: str = "mlnn") -> dict:
    """The law's plotted e(t) and τ(t) (the times of e's samples as ``t``)."""
    return driver.execute_script(f"const d = {_model('source-' + kind)}.data; "
                                 "return {t: Array.from(d.t_e), e: Array.from(d.e), tau: Array.from(d.tau)}")


def _text(driver, name: str) -> str:
    return driver.execute_script(f"return {_model(name)}.text")


def _metrics(driver) -> str:
    """The metrics table (in the texts under the plots, after the status line)."""
    return re.search(r"<table id='metrics-table'.*?</table>", _text(driver, "results"), re.S).group(0)


def _downloads(driver) -> str:
    return re.search(r"<div id='downloads'>.*?</div>", _text(driver, "results"), re.S).group(0)


@pytest.mark.slow
def test_page_loads_without_console_errors(page):
    errors = [e for e in page.get_log("browser") if e.get("level") == "SEVERE"]
    assert errors == []
    assert "ISE" in _metrics(page) and "raw ISE" in _metrics(page)
    assert len(_data(page)["t"]) > 100


@pytest.mark.slow
def test_gain_and_deadzone_sliders_change_the_plots_and_the_metrics(page):
    d0, m0 = _data(page), _metrics(page)
    _move(page, "slider-mlnn-controller.K", 20.0)
    d1, m1 = _data(page), _metrics(page)
    assert not np.allclose(d0["e"], d1["e"]) and m1 != m0
    # a larger gain on r: a smaller tracking error (ISE in the first row)
    ise = [float(re.search(r"ISE ∫‖e‖² dt</td><td>[^<]*</td><td[^>]*>([^<]+)<", m).group(1)) for m in (m0, m1)]
    assert ise[1] < ise[0]
    _move(page, "slider-actuator.deadzone.d_plus", 1.0)  # the deadzone outgrows its inverse (d̄⁺ = 0.4)
    d2, m2 = _data(page), _metrics(page)
    assert not np.allclose(d1["tau"], d2["tau"]) and m2 != m1
    assert _text(page, "error-actuator.deadzone.d_plus") == ""
    assert [e for e in page.get_log("browser") if e.get("level") == "SEVERE"] == []


@pytest.mark.slow
def test_a_refused_value_shows_the_schema_message_beside_the_control(page):
    n = _run_number(page)
    page.execute_script(f"const s = {_model('slider-mlnn-controller.K')}; s.value = 0; s.value_throttled = 0;")
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(page, 30).until(lambda d: _text(d, "error-mlnn-controller.K") != "")
    assert "must be &gt; 0" in _text(page, "error-mlnn-controller.K")
    time.sleep(0.5)
    assert _run_number(page) == n  # nothing ran
    _move(page, "slider-mlnn-controller.K", 20.0)
    assert _text(page, "error-mlnn-controller.K") == ""


@pytest.mark.slow
def test_the_toml_download_loads_back_to_the_scenario_shown(page, tmp_path):
    _move(page, "slider-mlnn-controller.K", 21.5)
    _move(page, "slider-actuator.deadzone.d_plus", 0.9)
    links = re.findall(r"href='([^']+\.toml)'", _downloads(page))
    assert links
    text = page.execute_async_script("const done = arguments[arguments.length - 1]; "
                                     "fetch(arguments[0]).then(r => r.text()).then(done)", links[0])
    (tmp_path / "downloaded.toml").write_text(text)
    loaded = Scenario.from_toml(tmp_path / "downloaded.toml")
    import html

    shown = html.unescape(re.search(r"<pre id='scenario-toml'>(.*)</pre>", _text(page, "results"), re.S).group(1))
    (tmp_path / "shown.toml").write_text(shown)
    assert loaded == Scenario.from_toml(tmp_path / "shown.toml")
    assert loaded.controller.kind == "mlnn" and loaded.controller.K == 21.5
    assert loaded.actuator.deadzone.d_plus == 0.9
    parquet = re.findall(r"href='([^']+\.parquet)'", _downloads(page))
    size = page.execute_async_script("const done = arguments[arguments.length - 1]; "
                                     "fetch(arguments[0]).then(r => r.arrayBuffer()).then(b => done(b.byteLength))",
                                     parquet[0])
    assert size > 1000


@pytest.mark.slow
def test_a_diverging_setting_shows_the_divergence(page):
    _move(page, "slider-mlnn-controller.c_w", 50.0)
    text = _text(page, "diverged")
    assert "Multilayer NN: simulation diverged at t = " in text and "q = [" in text
    assert _data(page)["t"] == []  # no broken plot
    _move(page, "slider-mlnn-controller.c_w", 5.0)  # the server survived
    assert _text(page, "diverged") == "" and len(_data(page)["t"]) > 100


@pytest.mark.slow
def test_slider_to_redraw_latency(page):
    """The benchmark figure: milliseconds from a slider release to the redrawn plots."""
    status: list[str] = []
    two = [_move(page, "slider-mlnn-controller.K", k, status) for k in (6.0, 7.0, 8.0, 9.0, 10.0)]
    print(f"\nexplore latency, thesis arm, MLNN, 10 s at dt = 2 ms: median {np.median(two):.0f} ms "
          f"(min {min(two):.0f}, max {max(two):.0f}, {len(two)} moves; load {os.getloadavg()[0]:.1f}); "
          f"last status: {status[-1]}")
    n = _run_number(page)
    page.execute_script(f"const s = {_model('plant')}; s.value = 'panda-track';")
    _wait_run(page, n)
    page.execute_script(f"const b = {_model('controllers')}; b.active = [0];")  # PID alone
    _wait_run(page, n + 1)
    seven = [_move(page, "slider-actuator.deadzone.d_plus", k, status) for k in (1.2, 1.4, 1.6)]
    print(f"explore latency, 7-joint Panda arm, PID, 10 s at dt = 2 ms: median {np.median(seven):.0f} ms "
          f"(min {min(seven):.0f}, max {max(seven):.0f}, {len(seven)} moves); last status: {status[-1]}")
    assert all(ms > 0 for ms in two + seven)


# ---- the command ----------------------------------------------------------------------------
def _explore_cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "neuroadapt", "explore", *args, "--no-show"], env=env,
                          capture_output=True, text=True, timeout=120)


def test_the_command_refuses_bad_input_with_exit_code_2(tmp_path):
    r = _explore_cli("no-such-preset")
    assert r.returncode == 2 and "neither a preset" in r.stderr and "Traceback" not in r.stderr
    f = tmp_path / "code.toml"
    f.write_text('[controller]\nkind = "python"\ncallable = "os:getcwd"\n')
    r = _explore_cli(str(f))
    assert r.returncode == 2 and "runs no code" in r.stderr and "Traceback" not in r.stderr
    with socket.socket() as s:  # a port in use
        s.bind(("127.0.0.1", 0))
        s.listen()
        r = _explore_cli("--port", str(s.getsockname()[1]))
    assert r.returncode == 2 and "cannot serve" in r.stderr and "Traceback" not in r.stderr


def test_equal_effort_scales_every_law_to_one_rms_torque():
    ex = Explorer(preset("thesis-2link", overrides={"simulation.horizon": 4.0}))
    assert ex.select(["mlnn", "pid"]) is None
    ex.equal_effort, ex.effort_target = True, 15.0
    runs = ex.run()
    for k, run in runs.items():
        assert run.ok and run.scale is not None, (k, run.refused)
        assert abs(run.result.metrics["rms_tau"] - 15.0) <= 0.01 * 15.0  # match_effort's rtol
        gains = type(run.scenario.controller).gains
        g = gains[0]
        before, after = getattr(ex.scenario(k).controller, g), getattr(run.scenario.controller, g)
        assert np.allclose(np.asarray(after), run.scale * np.asarray(before))
    # a target a law cannot reach is that law's refusal, with the reason, not an exception
    ex.effort_target = 6.0
    runs = ex.run()
    assert not runs["mlnn"].ok and "not reachable" in runs["mlnn"].refused
