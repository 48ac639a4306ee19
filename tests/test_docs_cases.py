"""docs/cases.md is generated from the case registry (`tlsph cases --markdown > docs/cases.md`): keep it in step."""

from pathlib import Path

from tlsph.cli import casedoc
from tlsph.plan import cases

DOC = Path(__file__).resolve().parents[1] / "docs" / "cases.md"


def test_cases_md_matches_the_registry():
    assert DOC.read_text(encoding="utf-8") == casedoc.markdown(), (
        "docs/cases.md is out of date: regenerate it with `.venv/bin/tlsph cases --markdown > docs/cases.md`"
    )


def test_cases_md_lists_every_case():
    text = DOC.read_text(encoding="utf-8")
    for name in cases.REGISTRY:
        assert f"| `{name}` |" in text, name
