"""The scenario reference page is generated from the schema and checked in current."""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from typing import Optional

from pydantic import BaseModel

from neuroadapt.definitions import controllers as ctl
from neuroadapt.faces import docs_gen
from neuroadapt.simulation.scenario.sections import PosFloat
from neuroadapt.simulation.scenario.schema import Scenario

PAGE = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"


def test_checked_in_page_is_current():
    assert PAGE.read_text() == docs_gen.render(), \
        "docs/scenario.md is not current: run `python -m neuroadapt.faces.docs_gen` and commit it"


def _paths(model: type[BaseModel], prefix: str = ""):
    for name, info in model.model_fields.items():
        yield prefix + (info.alias or name)  # the scenario's name (plant.model is the alias of Plant.source)
        ann = info.annotation
        if inspect.isclass(ann) and issubclass(ann, BaseModel):
            yield from _paths(ann, f"{prefix}{name}.")


def _rows(text: str) -> dict[str, list[str]]:
    """First cell (a `path`) → the row's cells, for every table row of ``text``."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"\| `([^`]+)` \|", line)
        if m:
            out[m.group(1)] = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
    return out


def test_every_field_has_type_default_and_description():
    text = docs_gen.render()
    rows = _rows(text.split("## `[controller]`")[0])
    for path in _paths(Scenario):
        if path == "controller" or path.startswith("controller."):
            continue
        assert path in rows, path
        _, typ, default, desc = rows[path]
        assert typ and default and desc, (path, rows[path])
    assert rows["simulation.dt"][1:3] == ["float > 0", "`0.0001`"]
    assert rows["simulation.q0"][1:3] == ["list[float] or none", "none"]
    assert rows["controller"][1] == "table (by kind)"


def test_every_controller_kind_with_its_fields_and_one_link_defaults():
    text = docs_gen.render()
    body = text.split("## `[controller]`")[1].split("\n## ")[0]
    sections = re.split(r"^### `kind = \"(\w+)\"`$", body, flags=re.M)
    kinds = dict(zip(sections[1::2], sections[2::2]))
    assert list(kinds) == list(ctl.KINDS)
    for kind, cls in ctl.KINDS.items():
        rows = _rows(kinds[kind])
        assert set(rows) == {f"controller.{f}" for f in cls.model_fields}, kind
        one = ctl.ONE_LINK_DEFAULTS.get(kind, {})
        for field, value in one.items():
            assert rows[f"controller.{field}"][3] == f"`{value!r}`", (kind, field)
        info = cls.model_fields["alpha"]
        assert rows["controller.alpha"][2] == f"`{info.default!r}`"


def test_type_names():
    assert docs_gen.type_name(float, PosFloat.__metadata__) == "float > 0"
    assert docs_gen.type_name(Optional[PosFloat]) == "float > 0 or none"
    assert docs_gen.type_name(list[list[float]]) == "list[list[float]]"


def test_check_mode(tmp_path):
    page = tmp_path / "scenario.md"
    assert docs_gen.main(["--out", str(page), "--check"]) == 1
    assert docs_gen.main(["--out", str(page)]) == 0
    assert docs_gen.main(["--out", str(page), "--check"]) == 0
    page.write_text(page.read_text().replace("float > 0", "float"))
    assert docs_gen.main(["--out", str(page), "--check"]) == 1
