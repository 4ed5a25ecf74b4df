"""Import rules (architecture.md style rule 12): the firmware never knows the plant or the link."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _imports(package: str) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        mods = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods.add(node.module.split(".")[0])
        found[str(path.relative_to(ROOT))] = mods
    return found


def test_firmware_model_never_imports_fcsim_or_gcs_bridge():
    bad = {f: m & {"fcsim", "gcs_bridge"} for f, m in _imports("firmware_model").items()}
    assert not {f: m for f, m in bad.items() if m}


def test_gcs_bridge_never_imports_the_plant():
    bad = {f: m & {"fcsim"} for f, m in _imports("gcs_bridge").items()}
    assert not {f: m for f, m in bad.items() if m}


def test_only_pacing_reads_the_wall_clock():
    offenders = []
    for pkg in ("fcsim", "firmware_model", "gcs_bridge"):
        for f, mods in _imports(pkg).items():
            if "time" in mods and not f.endswith(("fcsim/pacing.py",)):
                offenders.append(f)
    assert offenders == []
