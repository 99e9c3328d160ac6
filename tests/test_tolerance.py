"""simulation.tolerance: the chosen step meets the tolerance against a run 100x finer, its
estimate is within a factor 3 of that true error, the steps are bounded, bad input is refused."""

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation import accuracy
from neuroadapt.simulation.scenario.files import MAX_STEPS
from neuroadapt.simulation.simulate import Pilots, simulate, simulate_batch

THESIS_LAWS = [("pid", None), ("adaptive", None), ("composite", None), ("slnn", "thesis"), ("slnn", "corrected"),
               ("mlnn", "thesis"), ("mlnn", "corrected"), ("computed_torque", None), ("pd_gravity", None),
               ("open_loop", None)]


def _true_error(s, choice):
    """max |q − q_fine| on the grid of the first pilot step, q_fine at dt / 100."""
    grid_step = 2 * choice.pilots[0][0]  # the first pair's coarse step is the comparison grid
    m = round(grid_step / choice.dt)
    q = simulate(s.with_overrides({"simulation.dt": choice.dt, "simulation.stride": m})).q
    q_fine = simulate(s.with_overrides({"simulation.dt": choice.dt / 100, "simulation.stride": 100 * m})).q
    return float(np.max(np.abs(q - q_fine)))


def _check(s, tol):
    choice = accuracy.choose_step(s.with_overrides({"simulation.tolerance": tol}), Pilots(record=False))
    true = _true_error(s, choice)
    assert true <= tol, (choice, true)
    assert true / 3 <= choice.estimate <= 3 * true, (choice, true)
    steps = round(s.simulation.horizon / choice.dt)
    # halving: the pilots cost less than four times the chosen run (a geometric series from
    # the first step, plus discarded diverging pilots, each at most as long as the first kept)
    assert choice.pilot_steps <= 4 * steps + 4 * round(s.simulation.horizon / (2 * choice.pilots[0][0]))
    return choice


@pytest.mark.parametrize("kind,variant", THESIS_LAWS)
def test_tolerance_met_on_every_law_of_the_thesis_arm(kind, variant):
    s = na.preset("thesis-2link", controller=kind, variant=variant, overrides={"simulation.horizon": 2.0})
    _check(s, 1e-5)


def _chattering():
    # one-link motor held at a constant position by PID: τ crosses 0 thousands of times and the
    # inverse deadzone jumps between +d⁺ and −d⁻ (the right-hand side is discontinuous)
    return na.preset("thesis-1link", controller="pid", overrides={
        "reference.kind": "constant", "simulation.horizon": 2.0, "simulation.q0": [2.3]})


def test_case_built_to_chatter():
    s = _chattering()
    r = simulate(s.with_overrides({"simulation.stride": 1}))  # every step: count each crossing
    assert np.sum(np.diff(np.sign(r.tau[:, 0])) != 0) > 1000  # it does chatter
    choice = _check(s, 1e-4)
    assert 0.5 < choice.order < 1.5  # first order, not four


def test_run_reports_step_and_estimate_and_is_the_run_at_that_step():
    s = na.preset("thesis-2link", controller="pid", overrides={"simulation.horizon": 1.0})
    st = s.with_overrides({"simulation.tolerance": 1e-5})
    r = simulate(st)
    choice = accuracy.choose_step(st, Pilots(record=False))
    assert r.metrics["dt"] == choice.dt and r.metrics["error_estimate"] == choice.estimate
    assert r.scenario.simulation.dt == choice.dt and r.info["tolerance"] == 1e-5
    plain = simulate(s.with_overrides({"simulation.dt": choice.dt}))
    assert np.array_equal(plain.q, r.q) and plain.metrics["ise"] == r.metrics["ise"]
    (item,) = simulate_batch([st])  # the batch chooses the same step, same bits
    assert item.metrics["ise"] == r.metrics["ise"] and item.metrics["dt"] == choice.dt


def test_sampled_controller_step_divides_the_period():
    s = na.preset("thesis-2link", controller="pid", overrides={
        "simulation.horizon": 1.0, "controller.period": 0.003, "simulation.tolerance": 1e-5})
    choice = accuracy.choose_step(s, Pilots(record=False))
    m = 0.003 / choice.dt
    assert abs(m - round(m)) < 1e-9 and round(m) >= 1


def test_default_step_unchanged_and_overrides_switch():
    s = na.preset("thesis-2link")
    assert s.simulation.dt == 1e-4 and s.simulation.tolerance is None
    t = s.with_overrides({"simulation.tolerance": 1e-5})
    assert t.simulation.dt is None and t.simulation.tolerance == 1e-5
    assert t.with_overrides({"simulation.dt": 1e-3}).simulation.tolerance is None


@pytest.mark.parametrize("sim,words", [
    ({"dt": 1e-3, "tolerance": 1e-5}, ["simulation.dt", "simulation.tolerance", "not both"]),
    ({"tolerance": 0.0}, ["tolerance"]),
    ({"tolerance": -1e-3}, ["tolerance"]),
    ({"tolerance": 1e-12}, ["simulation.tolerance", "1e-10"]),
    ({"tolerance": 1e-5, "method": "solve_ivp"}, ["simulation.tolerance", "solve_ivp"]),
])
def test_bad_tolerance_refused(sim, words):
    with pytest.raises(ScenarioError) as err:
        na.Scenario.from_dict({"simulation": sim})
    assert all(w in str(err.value) for w in words), str(err.value)


def test_unreachable_tolerance_refused_with_smallest_reachable(monkeypatch):
    # a cap of 20 000 steps instead of 50 000 000, so that the refusal is fast
    monkeypatch.setattr(accuracy, "MAX_STEPS", 20_000)
    s = _chattering().with_overrides({"simulation.tolerance": 1e-8})
    with pytest.raises(ScenarioError) as err:
        accuracy.choose_step(s, Pilots(record=False))
    msg = str(err.value)
    assert "simulation.tolerance = 1e-08" in msg and "smallest tolerance reachable" in msg, msg
    assert MAX_STEPS == 50_000_000


def test_chain_plant_meets_tolerance():
    s = na.preset("panda-track", overrides={"simulation.horizon": 0.2})
    choice = accuracy.choose_step(s.with_overrides({"simulation.tolerance": 1e-4}), Pilots(record=False))
    assert _true_error(s, choice) <= 1e-4


def test_stateful_actuator_elements_step_divides_the_delay():
    s = na.preset("thesis-2link", controller="pid", overrides={
        "simulation.horizon": 0.5, "actuator.chain": ["delay", "backlash", "saturation"],
        "actuator.delay.delay": 0.0015})
    choice = accuracy.choose_step(s.with_overrides({"simulation.tolerance": 1e-4}), Pilots(record=False))
    m = 0.0015 / choice.dt
    assert abs(m - round(m)) < 1e-9
    assert _true_error(s, choice) <= 1e-4


_ARRAYS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "e", "r", "tau", "u", "tau_in", "f_hat", "f_true",
           "d_plus", "d_minus")


@pytest.mark.parametrize("recording", [{}, {"simulation.stride": 3}, {"simulation.record_dt": 0.004},
                                       {"simulation.stride": 7}])
def test_tolerance_run_is_its_pilot_bit_for_bit(monkeypatch, recording):
    # the run delivered is the pilot at the step chosen, recorded as the run records: every step
    # (1 ms default at these steps), every 3rd step (not a divisor of the comparison grid's 1, 2,
    # 4 steps: the pilots record every step, the run's samples are every third) or every 4 ms;
    # every 7th step would take 7 times the run's samples: run again at the step chosen
    s = na.preset("thesis-2link", controller="adaptive", overrides={"simulation.horizon": 2.0, **recording})
    st = s.with_overrides({"simulation.tolerance": 1e-4})
    from neuroadapt.simulation import simulate as sim_module

    runs = []
    real = sim_module._run
    monkeypatch.setattr(sim_module, "_run", lambda sc, a, every=None: runs.append(sc.simulation.n_steps)
                        or real(sc, a, every))
    r = simulate(st)
    monkeypatch.setattr(sim_module, "_run", real)
    dt = r.metrics["dt"]
    again = round(2.0 / dt) if recording.get("simulation.stride") == 7 else 0
    assert sum(runs) == r.info["pilot_steps"] + again and round(2.0 / dt) in runs  # the run is a pilot
    plain = simulate(s.with_overrides({"simulation.dt": dt}))
    assert r.scenario == plain.scenario and r.scenario.simulation.record_every == plain.scenario.simulation.record_every
    for f in _ARRAYS:
        a, b = getattr(r, f), getattr(plain, f)
        assert a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes(), f
    assert list(r.states) == list(plain.states)
    assert all(np.array_equal(r.states[k], plain.states[k]) for k in r.states)
    extra = accuracy.metrics(accuracy.StepChoice(dt, r.metrics["error_estimate"], r.metrics["error_order"]))
    assert r.metrics == {**plain.metrics, **extra}
    (item,) = simulate_batch([st])  # the batch's item: the same pilot's metrics
    assert item.metrics == r.metrics
