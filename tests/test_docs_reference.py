"""The reference docs list what ships: every module in docs/architecture.md,
every stack config in docs/config.md."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _listed(doc: str, root: Path, module: Path) -> bool:
    """``module`` appears as `folder/name.py`, or as `name.py` in a row that
    also names a module of its folder (`folder/other.py`, `name.py`)."""
    relative = module.relative_to(root).as_posix()
    if f"`{relative}`" in doc:
        return True
    folder = module.parent.relative_to(root).as_posix()
    return any(f"`{folder}/" in line and f"`{module.name}`" in line for line in doc.splitlines())


def test_architecture_lists_every_module():
    doc = (REPO / "docs" / "architecture.md").read_text()
    roots = [REPO / "src" / "layered_locomotion", REPO / "plugins" / "layered_locomotion_plugins" / "mpc"]
    missing = [
        str(module.relative_to(REPO))
        for root in roots
        for module in sorted(root.rglob("*.py"))
        if module.name != "__init__.py" and not _listed(doc, root, module)
    ]
    assert not missing, f"docs/architecture.md does not list {missing}"


def test_config_doc_lists_every_shipped_config():
    doc = (REPO / "docs" / "config.md").read_text()
    missing = [path.name for path in sorted((REPO / "configs").glob("*.yaml")) if f"`{path.name}`" not in doc]
    assert not missing, f"docs/config.md does not list {missing}"
