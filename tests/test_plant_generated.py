"""The committed generated dynamics are exactly what the derivation script produces."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_regenerating_dynamics_gives_committed_file() -> None:
    spec = importlib.util.spec_from_file_location(
        "derive_dynamics", ROOT / "scripts" / "derive_dynamics.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    generated = module.derive()
    committed = (ROOT / "hha_plant" / "_generated_dynamics.py").read_text()
    assert generated == committed, "run: python scripts/derive_dynamics.py"
