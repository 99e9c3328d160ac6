"""A corpus of bad scenario files: each must give exit 2 and a message naming the field.

Every file in ``tests/bad_scenarios/`` starts with ``# expect: A; B; ...``: substrings
that must all appear in the error message (the field path first).  The files are
loaded by ``neuroadapt run`` (and ``scenario check``), which must fail before any
simulation or output.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from neuroadapt.faces.cli import app
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.scenario.schema import Scenario

CORPUS = Path(__file__).parent / "bad_scenarios"
FILES = sorted(CORPUS.glob("*.toml"))


def expected(path: Path) -> list[str]:
    first = path.read_bytes().split(b"\n", 1)[0].decode("ascii")
    assert first.startswith("# expect:"), f"{path.name}: first line must be '# expect: ...'"
    return [x.strip() for x in first.removeprefix("# expect:").split(";") if x.strip()]


def test_corpus_is_large_and_varied():
    assert len(FILES) >= 20
    names = {p.stem for p in FILES}
    for kind in ("unknown_key", "wrong_type", "nan", "inf", "empty", "binary", "invalid_toml", "W_hat0", "V_hat0"):
        assert any(kind in n for n in names), kind


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_file_is_rejected_naming_the_field(path, tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(path), "--out", str(out)])
    assert res.exit_code == 2, (res.exit_code, res.output, res.stderr)
    message = " ".join(res.stderr.split())
    for part in expected(path):
        assert part in message, f"{path.name}: {part!r} not in {message!r}"
    assert res.stdout == ""
    assert list(tmp_path.iterdir()) == []  # no output folder, not even a temporary one


@pytest.mark.parametrize("path", FILES[:5], ids=[p.stem for p in FILES[:5]])
def test_scenario_check_agrees(path):
    res = CliRunner().invoke(app, ["scenario", "check", str(path)])
    assert res.exit_code == 2


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_library_raises_scenario_error(path):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_toml(path)
    assert expected(path)[0] in " ".join(str(err.value).split())
