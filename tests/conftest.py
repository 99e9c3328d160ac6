import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20210712)


@pytest.fixture(scope="session")
def reproduction_dir(tmp_path_factory):
    """One run of ``neuroadapt reproduce thesis`` shared by the tests that read its output
    (test_reproduce.py, test_report_browser.py)."""
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    target = tmp_path_factory.mktemp("repro") / "reproduction"
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(target)])
    assert result.exit_code == 0, result.output
    assert "total time:" in result.output
    return target
