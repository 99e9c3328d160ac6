"""Cross-references: every citation of a docs/conventions.md section, every relative
Markdown link and every anchor in the repository points at something that exists, and
nothing cites the conventions by a file the repository does not carry."""

from __future__ import annotations

import re
import subprocess
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONVENTIONS = ROOT / "docs" / "conventions.md"
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yml", ".yaml", ".json", ".html", ".rst"}

#: Where each old citation went, for the message (so a branch that adds one knows what to write).
OLD_TO_NEW = ("§1 → §1 (units, signs) or §2.1 (the arm's names), §2 → §3.1 / §3.2, §3 → §4.4, §4 → §4 "
              "(§4.1 one link, §4.2 two links, §4.3 initial states), row N → §5.N, §5 → §6, §6 → §7, "
              "§7 → §8 (§8.4 for the MLNN's gain on r)")

_FORBIDDEN = re.compile(r"\bSPEC\b|\.\./shared")
_CITATION = re.compile(r"conventions\.md((?:(?:\s*,\s*|\s+and\s+|\s*)§\s*\d+(?:\.\d+)*)+)")
_SECTION = re.compile(r"§\s*(\d+(?:\.\d+)*)")
_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def repo_files() -> list[Path]:
    """The repository's text files: ``git ls-files`` (tracked and new), else a walk."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split("\n")
        paths = [ROOT / p for p in out if p]
    except (OSError, subprocess.CalledProcessError):
        paths = [p for p in ROOT.rglob("*") if ".git" not in p.parts]
    return sorted(p for p in paths if p.is_file() and (p.suffix in SUFFIXES or p.name == "README"))


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        return None


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, markup and punctuation dropped
    (hyphens and underscores kept), spaces to hyphens."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text).lower()
    out = []
    for ch in text:
        if ch in " -_" or unicodedata.category(ch)[0] in "LN":
            out.append("-" if ch == " " else ch)
    return "".join(out)


def headings(path: Path) -> list[str]:
    """The headings of a Markdown file (outside fenced code)."""
    found, fenced = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        m = None if fenced else _HEADING.match(line)
        if m:
            found.append(m.group(2))
    return found


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for h in headings(path):
        s = slug(h)
        n = seen.get(s, 0)
        out.add(s if n == 0 else f"{s}-{n}")
        seen[s] = n + 1
    return out


def conventions_sections() -> set[str]:
    """Section numbers of docs/conventions.md: ``## 5. …`` → "5", ``### 5.7 …`` → "5.7"."""
    out = set()
    for h in headings(CONVENTIONS):
        m = re.match(r"(\d+(?:\.\d+)*)\.?\s", h)
        if m:
            out.add(m.group(1))
    return out


def test_conventions_page_has_numbered_sections():
    sections = conventions_sections()
    assert {str(i) for i in range(1, 9)} <= sections
    assert {f"5.{i}" for i in range(1, 8)} <= sections  # the seven code/text disagreements


def test_slug_matches_github():
    assert slug("8.4 Unequal gains: the MLNN's effective gain on r") == "84-unequal-gains-the-mlnns-effective-gain-on-r"
    assert slug("`[actuator.deadzone]`") == "actuatordeadzone"
    assert slug("Thesis code versus thesis text: the `thesis` and `corrected` variants") == \
        "thesis-code-versus-thesis-text-the-thesis-and-corrected-variants"


def test_nothing_cites_a_file_the_repository_does_not_carry():
    here = Path(__file__).resolve()
    bad = []
    for path in repo_files():
        text = _text(path)
        if text is None or path.resolve() == here:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if _FORBIDDEN.search(line):
                bad.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:120]}")
    assert not bad, ("these lines cite 'SPEC' or ../shared, which the repository does not carry; cite "
                     "docs/conventions.md §N instead (old → new: " + OLD_TO_NEW + "):\n" + "\n".join(bad))


def test_every_cited_conventions_section_exists():
    sections = conventions_sections()
    bad, count = [], 0
    for path in repo_files():
        text = _text(path)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for m in _CITATION.finditer(line):
                for sec in _SECTION.findall(m.group(1)):
                    count += 1
                    if sec not in sections:
                        bad.append(f"{path.relative_to(ROOT)}:{n}: §{sec}")
    assert count > 20  # the code, the docs and the reports do cite it
    assert not bad, (f"these citations of docs/conventions.md name a section it does not have (it has "
                     f"{', '.join(sorted(sections, key=lambda s: [int(x) for x in s.split('.')]))}):\n"
                     + "\n".join(bad))


def _markdown_files() -> list[Path]:
    return [p for p in repo_files() if p.suffix == ".md"]


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_and_anchors_exist(path):
    bad = []
    fenced = False
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced:
            continue
        for m in _LINK.finditer(line):
            target = m.group(1) or m.group(2)
            if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:, data:
                continue
            file_part, _, anchor = target.partition("#")
            dest = (path.parent / file_part).resolve() if file_part else path
            if not dest.exists():
                bad.append(f"line {n}: {target}: no file {file_part}")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                bad.append(f"line {n}: {target}: {dest.name} has no heading with anchor #{anchor}")
    assert not bad, f"{path.relative_to(ROOT)}:\n" + "\n".join(bad)
