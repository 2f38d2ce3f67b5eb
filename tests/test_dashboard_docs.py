"""docs/dashboard.png is the page of the dashboard's current code.

``scripts/dashboard_screenshot.py`` takes the picture from the running dashboard and
records the digest of ``dashboard/*.py`` it ran (``dashboard.code_digest``) in
``docs/dashboard.png.sha256``; any change of the dashboard's code fails this test until
the picture is remade. A digest of the contents, not file times: a clone resets times.
"""

from __future__ import annotations

from pathlib import Path

from dashboard import code_digest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_the_screenshot_is_of_the_current_dashboard_code() -> None:
    recorded = (DOCS / "dashboard.png.sha256").read_text().strip()
    assert recorded == code_digest(), (
        "docs/dashboard.png predates the dashboard's code: remake it with "
        "`.venv/bin/python scripts/dashboard_screenshot.py`"
    )


def test_the_digest_follows_every_dashboard_module(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import dashboard

    before = code_digest()
    fake = tmp_path / "__init__.py"
    fake.write_text(Path(dashboard.__file__).read_text())
    (tmp_path / "scene.py").write_text("x = 1\n")
    monkeypatch.setattr(dashboard, "__file__", str(fake))
    first = code_digest()
    assert first != before  # another set of files, another digest
    (tmp_path / "scene.py").write_text("x = 2\n")
    assert code_digest() != first  # one changed module, another digest
