"""backend/docs/deployment.md names every setting (a new setting without a line there fails)."""

from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "backend" / "docs" / "deployment.md"


def test_every_setting_is_named_on_the_deployment_page():
    from kinegraph.settings import Settings

    text = DOC.read_text()
    missing = [f"KINEGRAPH_{name.upper()}" for name in Settings.model_fields if f"KINEGRAPH_{name.upper()}" not in text]
    assert missing == [], f"backend/docs/deployment.md does not name {missing}"
