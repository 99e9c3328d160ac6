"""Messages a user reads: a suggestion for a misspelled preset, controller, field path or
section; no text of the validation library; ``--version``.  Nothing here simulates."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import tomli_w
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.faces.cli import app
from neuroadapt.errors import did_you_mean

CORPUS = Path(__file__).parent / "bad_scenarios"

#: Phrases of pydantic's own messages that must never reach a user.
PYDANTIC = ("Extra inputs are not permitted", "Input should be", "field '(scenario)'", "Value error,",
            "Field required", "Input tag", "does not match any of the expected tags", "valid dictionary or instance",
            "unable to interpret input", "For further information visit")


def stderr_of(*args: str):
    r = CliRunner().invoke(app, list(args))
    return r.exit_code, " ".join(r.stderr.split())


def test_did_you_mean():
    assert did_you_mean("simulaton", ["plant", "simulation"]) == "; did you mean 'simulation'?"
    assert did_you_mean("gamma_w", ["K", "Gamma_w", "Gamma_v"]) == "; did you mean 'Gamma_w'?"  # case
    assert did_you_mean("zzz", ["plant", "simulation"]) == ""


# ---- one suggestion per kind of name: (command line, the suggestion it must contain) --------
def _toml(tmp_path: Path, data: dict) -> str:
    p = tmp_path / "s.toml"
    p.write_text(tomli_w.dumps(data))
    return str(p)


MISSPELT = [
    ("preset", lambda tmp: ["run", "thesis-2lnk"], "did you mean 'thesis-2link'?"),
    ("preset, library", None, "did you mean 'thesis-1link'?"),
    ("controller, --controller", lambda tmp: ["run", "thesis-2link", "--controller", "mlnm"], "did you mean 'mlnn'?"),
    ("controller, --controllers", lambda tmp: ["compare", "thesis-2link", "-c", "pid,adaptiv"],
     "did you mean 'adaptive'?"),
    ("controller, file", lambda tmp: ["run", _toml(tmp, {"controller": {"kind": "adaptiv"}})],
     "did you mean 'adaptive'?"),
    ("field path, --set", lambda tmp: ["run", "thesis-2link", "--set", "simulation.dtt=1e-3"],
     "did you mean 'dt'?"),
    ("field path, --set, controller field", lambda tmp: ["run", "thesis-2link", "--set", "controller.gamma_w=3"],
     "did you mean 'Gamma_w'?"),
    ("field path, compare --set", lambda tmp: ["compare", "thesis-2link", "-c", "pid,adaptive", "--set",
                                               "controller.Kp=[1.0, 1.0]"], "did you mean 'kp'?"),
    ("section, --set", lambda tmp: ["run", "thesis-2link", "--set", "simulaton.dt=1e-3"],
     "did you mean 'simulation'?"),
    ("section, file", lambda tmp: ["run", _toml(tmp, {"simulaton": {"dt": 1e-3}})], "did you mean 'simulation'?"),
    ("nested section, file", lambda tmp: ["run", _toml(tmp, {"actuator": {"deadzon": {"d_plus": 0.3}}})],
     "did you mean 'deadzone'?"),
    ("field, file", lambda tmp: ["run", _toml(tmp, {"simulation": {"horizn": 1.0}})], "did you mean 'horizon'?"),
]


@pytest.mark.parametrize("what,args,suggestion", MISSPELT, ids=[m[0] for m in MISSPELT])
def test_misspelling_gets_the_right_suggestion(tmp_path, what, args, suggestion):
    if args is None:
        with pytest.raises(na.ScenarioError) as err:
            na.preset("thesis-1lnk")
        assert suggestion in str(err.value)
        return
    code, text = stderr_of(*args(tmp_path))
    assert code == 2, text
    assert suggestion in text, text
    for phrase in PYDANTIC:
        assert phrase not in text


def test_sweep_and_tune_paths_get_suggestions(tmp_path):
    from neuroadapt.studies import sweep
    from neuroadapt.studies.tune import spec as tune_spec

    d = {"name": "t", "samples": 2, "controllers": ["pid"],
         "base": {"preset": "thesis-2lnk"}, "params": []}
    with pytest.raises(na.ScenarioError) as err:
        sweep.from_dict(d)
    assert "did you mean 'thesis-2link'?" in str(err.value)
    d["base"] = {"preset": "thesis-2link"}
    d["params"] = [{"path": "actuator.deadzone.d_pluss", "kind": "uniform", "low": 0.3, "high": 0.4}]
    with pytest.raises(na.ScenarioError) as err:
        sweep.plan(sweep.from_dict(d))
    assert "did you mean 'actuator.deadzone.d_plus'?" in str(err.value)
    d["params"], d["controllers"], d["sampels"] = [], ["pidd"], 3
    with pytest.raises(na.ScenarioError) as err:
        sweep.from_dict(d)
    text = str(err.value)
    assert "did you mean 'pid'?" in text and "did you mean 'samples'?" in text
    assert not any(p in text for p in PYDANTIC), text
    t = {"controller": "pid", "base": {"preset": "thesis-1link"},
         "gain": [{"path": "controller.kpp", "low": 0.1, "high": 10.0}]}
    with pytest.raises(na.ScenarioError) as err:
        tune_spec.from_dict(t)
    assert "did you mean 'controller.kp'?" in str(err.value)
    t = {**t, "controller": "pdi", "gain": [{"path": "controller.kp", "low": 0.1, "high": 10.0}]}
    with pytest.raises(na.ScenarioError) as err:
        tune_spec.from_dict(t)
    assert "did you mean 'pid'?" in str(err.value)
    t = {**t, "controller": "pid", "objectiv": {"error": "ise"}}
    with pytest.raises(na.ScenarioError) as err:
        tune_spec.from_dict(t)
    assert "did you mean 'objective'?" in str(err.value)


# ---- no validation-library text, anywhere in the corpus ------------------------------------
@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.toml")), ids=lambda p: p.stem)
def test_no_pydantic_phrasing(path):
    with pytest.raises(na.ScenarioError) as err:
        na.Scenario.from_toml(path)
    text = str(err.value)
    for phrase in PYDANTIC:
        assert phrase not in text, (phrase, text)
    for line in text.splitlines()[1:]:  # each problem names its field (or the fields in its rule)
        assert line.strip().startswith("field '") or "." in line.split()[0], line


BAD_OVERRIDES = [{"simulation.dt": -1.0}, {"simulation.dt": "x"}, {"controller.L": 0}, {"controller.kind": "lqr"},
                 {"reference.offset": 2.5}, {"plant": 3}, {"actuator.deadzone.kind": "tri"},
                 {"simulation.seed": 1.5}, {"actuator.inverse.enabled": "maybe"}, {"controller.W_hat0": [[1.0]]},
                 {"reference.harmonics": [{"omega": [1.0, 1.0]}]}, {"actuator.chain": ["saturaton"]}]


@pytest.mark.parametrize("over", BAD_OVERRIDES, ids=[next(iter(o)) for o in BAD_OVERRIDES])
def test_no_pydantic_phrasing_in_overrides(over):
    with pytest.raises(na.ScenarioError) as err:
        na.preset("thesis-2link", overrides=over)
    text = str(err.value)
    assert not any(p in text for p in PYDANTIC), text
    assert next(iter(over)).split(".")[0] in text


def test_problems_name_real_fields():
    with pytest.raises(na.ScenarioError) as err:
        na.preset("thesis-2link", overrides={"controller.L": 0, "simulation.q0": [1.0]})
    fields = {p["field"] for p in err.value.problems}
    assert "controller.L" in fields  # not controller.mlnn.L: the path a user can --set


def test_version():
    r = CliRunner().invoke(app, ["--version"])
    assert r.exit_code == 0
    assert r.stdout.strip() == f"neuroadapt {na.__version__}"
    import importlib.metadata

    try:
        assert importlib.metadata.version("neuroadapt") == na.__version__
    except importlib.metadata.PackageNotFoundError:  # run from a source tree without installing
        pass


def test_deepcopy_safe():  # the suggestion helper does not alter its inputs
    choices = ["a", "B"]
    kept = copy.deepcopy(choices)
    did_you_mean("b", choices)
    assert choices == kept
