"""Which source files decide what a primitive is, read off the code itself.

The primitive-cache key hashes the text of every module a primitive's simulation runs
through.  A hand-kept list of those modules goes stale silently: a new helper that the
world starts to import changes the primitives without changing the key.  So the set is
the static import closure (every ``import`` and ``from … import``, at any depth of the
file, function-level imports included) of the simulation's entry modules, restricted
to this package and found by parsing, never by importing.

``snake_bullet.robot`` is left out on purpose: the key hashes the URDF *text* the
generator produces, so the robot package is covered through its output, and editing
how the URDF is memoised never discards a filled cache.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from pathlib import Path

PACKAGE = "snake_bullet"
#: The package folder (``snake_bullet/``) that module names are resolved under.
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
#: Covered through their output (the URDF text), so not walked.
NOT_WALKED = ("snake_bullet.robot",)


def module_file(name: str, root: Path = PACKAGE_ROOT) -> Path | None:
    """The source file of module ``name`` (``snake_bullet.sim.bullet_world``) under ``root``."""
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return None
    parts = name.split(".")[1:]
    base = root.joinpath(*parts) if parts else root
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imported_modules(path: Path, root: Path = PACKAGE_ROOT) -> set[str]:
    """The modules of this package that the file at ``path`` imports, anywhere in it."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            # ``from snake_bullet.sim import world`` imports the submodule ``world``.
            found.update(
                f"{node.module}.{alias.name}"
                for alias in node.names
                if module_file(f"{node.module}.{alias.name}", root) is not None
            )
    return {name for name in found if module_file(name, root) is not None}


def import_closure(entries: Iterable[str], root: Path = PACKAGE_ROOT) -> tuple[Path, ...]:
    """The files of ``entries`` and of everything they import within the package,
    sorted, without the packages in :data:`NOT_WALKED`.  Parent packages' ``__init__``
    files are not walked unless imported by name: they hold docstrings and the
    Gymnasium registration, nothing a simulation runs."""
    seen: set[str] = set()
    todo = list(entries)
    while todo:
        name = todo.pop()
        if name in seen or any(name == n or name.startswith(n + ".") for n in NOT_WALKED):
            continue
        path = module_file(name, root)
        if path is None:
            raise ValueError(f"{name} is not a module of {PACKAGE} under {root}")
        seen.add(name)
        todo.extend(imported_modules(path, root))
    files = {module_file(name, root) for name in seen}
    return tuple(sorted(p for p in files if p is not None))
