"""Citing: CITATION.cff (Citation File Format 1.2.0) and CITATION.bib describe this version of tlsph and the paper
it reproduces, with the paper's DOI; LICENSE is the MIT licence pyproject.toml declares.

PyYAML comes with dask (a dependency), so CITATION.cff is parsed as real YAML."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

import tlsph

REPO = Path(__file__).resolve().parents[1]
DOI = "10.1016/j.cma.2014.04.010"  # on the first page of the paper (Vignjevic et al. 2014, CMAME)


def cff() -> dict:
    return yaml.safe_load((REPO / "CITATION.cff").read_text())


def bib_entries() -> dict[str, dict[str, str]]:
    """CITATION.bib as {entry type: {field: value}} (one entry of each type), braces stripped."""
    text = (REPO / "CITATION.bib").read_text()
    out = {}
    for kind, body in re.findall(r"@(\w+)\s*\{\s*[^,]+,(.*?)\n\}", text, re.S):
        fields = dict(re.findall(r"^\s*(\w+)\s*=\s*(.+?),?\s*$", body, re.M))
        out[kind.lower()] = {k.lower(): v.strip().strip("{}").replace("{", "").replace("}", "")
                             for k, v in fields.items()}
    return out


def test_citation_cff_is_valid_and_of_this_version():
    c = cff()
    assert c["cff-version"] == "1.2.0"
    assert c["type"] == "software" and c["title"].startswith("tlsph") and c["message"]
    assert c["authors"] and all(a.get("name") or a.get("family-names") for a in c["authors"])
    assert c["version"] == tlsph.__version__
    assert c["license"] == "MIT"


def test_the_paper_is_referenced_with_its_doi_in_both_files():
    papers = [r for r in cff()["references"] if r["type"] == "article"]
    assert len(papers) == 1
    paper = papers[0]
    assert paper["doi"] == DOI and paper["year"] == 2014
    assert [a["family-names"] for a in paper["authors"]] == ["Vignjevic", "Djordjevic", "Gemkow", "De Vuyst",
                                                             "Campbell"]
    bib = bib_entries()
    assert bib["article"]["doi"] == paper["doi"]
    assert bib["article"]["year"] == str(paper["year"])
    assert bib["article"]["journal"] == paper["journal"]
    assert bib["software"]["version"] == tlsph.__version__
    assert bib["software"]["license"] == "MIT"


def test_the_version_is_one_number_everywhere():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["version"] == tlsph.__version__ == cff()["version"]


def test_license_is_the_mit_licence_pyproject_declares():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT"  # an SPDX expression (the TOML table form is deprecated by setuptools)
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License\n")
    assert "Copyright (c) 2026 tlsph developers" in text
    assert "Permission is hereby granted, free of charge" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text


def test_readme_says_how_to_cite():
    readme = (REPO / "README.md").read_text()
    section = readme.split("## Citing", 1)[1].split("\n## ", 1)[0]
    assert "CITATION.cff" in section and "CITATION.bib" in section and DOI in section
