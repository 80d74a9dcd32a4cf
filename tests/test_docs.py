"""The repository is self-contained: no file points outside it, and every pointer
into docs/ lands on a heading that exists.

Mutations tried: adding a citation of the team's physics notes file to a docstring
in snake_bullet/sim/friction.py fails the first test; renaming the heading
"Ratio 10 is not learned" in docs/physics.md fails the second (five pointers lose
their target: in paper.toml, ratio10.toml, physics.py, results.md and physics.md).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Pointers to files outside the repository (written split, so this file is clean).
FORBIDDEN = (
    "PHYSICS" + ".md",
    "../" + "shared",
    "/work" + "/",
    "/home" + "/",
    "team" + " notes",
)

#: ``docs/name.md#anchor`` or a relative ``(name.md#anchor)`` link inside docs/.
POINTER = re.compile(r"(?:docs/|\]\()?([\w-]+\.md)#([\w-]+)")


def _files() -> list[Path]:
    """The files git tracks: the repository, and nothing a user made inside the clone
    (a ``.venv`` there holds site-packages full of paths)."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "--cached"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in listed if name and (ROOT / name).is_file()]


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:  # figures and other binaries
        return None


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(doc: Path) -> set[str]:
    text = _text(doc) or ""
    return {slug(line.lstrip("#")) for line in text.splitlines() if line.startswith("#")}


def test_no_file_points_outside_the_repository():
    found = []
    for path in _files():
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), start=1):
            found += [f"{path.relative_to(ROOT)}:{number}: {s}" for s in FORBIDDEN if s in line]
    assert not found, "\n".join(found)


def test_every_pointer_into_docs_names_an_existing_heading():
    docs = ROOT / "docs"
    broken, seen = [], 0
    for path in _files():
        text = _text(path)
        if text is None:
            continue
        if path.suffix == ".md":  # links within the same page: [below](#anchor)
            for anchor in re.findall(r"\]\(#([\w-]+)\)", text):
                seen += 1
                if anchor not in _anchors(path):
                    broken.append(f"{path.relative_to(ROOT)}: #{anchor}")
        for name, anchor in POINTER.findall(text):
            if not (docs / name).is_file():
                continue  # README.md#... and the like: not a pointer into docs/
            seen += 1
            if anchor not in _anchors(docs / name):
                broken.append(f"{path.relative_to(ROOT)}: {name}#{anchor}")
    assert not broken, "\n".join(broken)
    assert seen >= 10  # the pointers that replaced the external citations are found


def test_slug_matches_github_for_the_headings_we_link():
    assert slug("## Table R: rotation spread over initial yaws".lstrip("#")) == (
        "table-r-rotation-spread-over-initial-yaws"
    )
    assert slug(" Why a capped viscous law, not tanh") == "why-a-capped-viscous-law-not-tanh"


def test_architecture_names_every_module():
    """docs/architecture.md has a row for every module and package folder of the two
    packages.  Mutation: delete the ``snake_bullet/sim/engines.py`` row and this fails."""
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    row = r"^\| `((?:snake_bullet|training)/[\w/]*(?:\.py|/))` \|"
    named = set(re.findall(row, doc, flags=re.MULTILINE))
    modules = {
        path.relative_to(ROOT).as_posix()
        for path in _files()
        if path.suffix == ".py" and path.relative_to(ROOT).parts[0] in ("snake_bullet", "training")
    }
    wanted = {m for m in modules if not m.endswith("/__init__.py")}
    wanted |= {m.removesuffix("__init__.py") for m in modules if m.endswith("/__init__.py")}
    wanted -= {"snake_bullet/", "training/"}  # the two packages are the doc's sections
    wanted |= {m for m in modules if m in ("snake_bullet/__init__.py", "training/__init__.py")}
    missing = sorted(wanted - named)
    assert not missing, f"docs/architecture.md lacks: {missing}"
    stale = sorted(n for n in named if not (ROOT / n).exists())
    assert not stale, f"docs/architecture.md names modules that do not exist: {stale}"
