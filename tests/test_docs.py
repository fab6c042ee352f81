"""The documentation a reader can follow: code cites only what is in the repository.

Two rules, checked on the text of the repository's own files:

1. No source file cites a document that is not in the repository: the former model
   spec (``AMAPS-MODEL``, "spec N", "the spec's ..."), the engine notes
   (``ENGINE-NOTES``), "the brief", or a project issue ("issue N", "regression test N",
   "the issue's bound"). Public MuJoCo issues stay citable, written "MuJoCo issue N".
2. Every ``docs/model.md §N`` (or ``§N.M``) cited anywhere names a section that exists
   in docs/model.md, and the document's own "§N" cross-references resolve.

Each checker is also run on small made-up texts, so that a checker that matches nothing
cannot pass unnoticed.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL_DOC = ROOT / "docs" / "model.md"
SOURCE_DIRS = ("analytic", "amaps_mj", "tests", "benchmarks")
SUFFIXES = (".py", ".md")
THIS_FILE = Path(__file__).resolve()

FORBIDDEN = re.compile(
    "|".join((
        r"AMAPS-MODEL",
        r"ENGINE-NOTES",
        r"shared/spec",
        r"\b[Tt]he brief\b",
        r"\bbrief's\b",
        r"(?<!MuJoCo )\b[Ii]ssues? #?\d+",
        r"\b[Rr]egression tests? \d",
        r"\bthe issue's\b",
        r"\b[Ss]pecs?(?: sections?)? §?\d",
        r"\b[Ss]pec §",
        r"\b[Tt]he spec's\b",
        r"\b[Tt]he spec prints\b",
        r"\bspec(?:-formula| formulas?\b| initial\b| state\b| energy\b| h\(0\))",
        r"spec_energy",
        r"spec_reference|SPEC_REFERENCE",
    ))
)
"""Citations of documents outside the repository (the variants found in the code)."""

MODEL_CITATION = re.compile(
    r"docs/model\.md\s*((?:§\d+(?:\.\d+)?(?:\s*(?:,|and|or|to|-)\s*)?)+)")
"""``docs/model.md §4.4 and §4.6``: the section numbers of one citation."""
SECTION_REF = re.compile(r"§(\d+(?:\.\d+)?)")
HEADING = re.compile(r"^(#{2,3})\s+(\d+(?:\.\d+)?)\.?\s+\S", re.MULTILINE)


def source_files() -> list[Path]:
    """The text files the rules apply to (this test file excluded: it names the patterns)."""
    out = []
    for d in SOURCE_DIRS:
        for path in sorted((ROOT / d).rglob("*")):
            if (path.suffix in SUFFIXES and path.is_file() and path.resolve() != THIS_FILE
                    and "__pycache__" not in path.parts):
                out.append(path)
    return out


def forbidden_citations(text: str) -> list[tuple[int, str]]:
    """(line number, matched text) of every citation of an outside document."""
    return [(n, m.group(0)) for n, line in enumerate(text.splitlines(), 1)
            for m in FORBIDDEN.finditer(line)]


def cited_sections(text: str) -> list[tuple[int, str]]:
    """(line number, "N" or "N.M") of every docs/model.md section cited in ``text``."""
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        for m in MODEL_CITATION.finditer(line):
            out += [(n, s) for s in SECTION_REF.findall(m.group(1))]
    return out


def model_sections(text: str) -> set[str]:
    """Section numbers of the document's numbered headings (## N. and ### N.M)."""
    return {m.group(2) for m in HEADING.finditer(text)}


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


# ------------------------------------------------------------------ the checkers themselves
@pytest.mark.parametrize("text", [
    "Equations (AMAPS-MODEL.md section 2)", "(MuJoCo's conventions, ENGINE-NOTES)",
    "the brief's budget", "The brief names rtol 1e-12", "Gyrostat rotor (issue 7)",
    "Issue 4: T0 - T(t)", "the other side of issue 3553", "tilt (spec 4)",
    "the spec section 4 initial state", "Spec sections 1 and 2", "spec §3",
    "the spec's T_final", "The spec prints 4 digits", "the spec formulas",
    "The spec-formula momentum", "from the spec state", "spec initial h",
    "def spec_energy(y):", "SPEC_REFERENCE = {", "Regression tests 2 and 3",
    "def test_momentum_is_the_gradient_of_the_spec_energy():",
    "def test_derived_quantities_match_the_spec_reference_values():",
    "1e-10 relative is the issue's bound",
])
def test_checker_flags_each_kind_of_outside_citation(text):
    assert forbidden_citations(text), text


@pytest.mark.parametrize("text", [
    "MuJoCo issue 2433: custom passive forces", "(MuJoCo issue 3553, PR 3554)",
    "spec = mujoco.MjSpec()", "spec.body(name).ipos", "sweep_with_progress(spec, n)",
    "A short hash of the spec (the name of its results file)",
    "The spec is compiled first", "see docs/model.md §6",
])
def test_checker_leaves_legitimate_text_alone(text):
    assert not forbidden_citations(text), text


def test_section_parser_reads_chained_citations():
    text = "x (docs/model.md §4.4 and §4.6, full) y\nz docs/model.md §12.1; DLMF sec. 22.20"
    assert cited_sections(text) == [(1, "4.4"), (1, "4.6"), (2, "12.1")]
    assert model_sections("## 4. Equations\n### 4.6 Fidelities\n## 12. Refs\n") == {
        "4", "4.6", "12"}


# ------------------------------------------------------------------------- the repository
def test_no_source_file_cites_an_outside_document():
    hits = [f"{_rel(p)}:{n}: {s}" for p in source_files()
            for n, s in forbidden_citations(p.read_text(encoding="utf-8"))]
    assert not hits, f"{len(hits)} citation(s) of documents outside the repository:\n" + \
        "\n".join(hits)


def test_readme_and_docs_cite_no_outside_document():
    paths = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    hits = [f"{_rel(p)}:{n}: {s}" for p in paths
            for n, s in forbidden_citations(p.read_text(encoding="utf-8"))]
    assert not hits, "\n".join(hits)


def test_model_doc_sections_are_numbered_in_order():
    """Stable anchors: sections 1..N in order, subsections N.1.. inside their section."""
    text = MODEL_DOC.read_text(encoding="utf-8")
    top, sub = 0, 0
    found = HEADING.findall(text)
    assert found, "docs/model.md has no numbered sections"
    for level, num in found:
        if level == "##":
            top, sub = top + 1, 0
            assert num == str(top), f"section {num} where {top} was expected"
        else:
            sub += 1
            assert num == f"{top}.{sub}", f"subsection {num} where {top}.{sub} was expected"


def test_every_cited_model_section_exists():
    sections = model_sections(MODEL_DOC.read_text(encoding="utf-8"))
    paths = [*source_files(), ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    bad = [f"{_rel(p)}:{n}: §{s}" for p in paths
           for n, s in cited_sections(p.read_text(encoding="utf-8")) if s not in sections]
    assert not bad, "docs/model.md has no such section:\n" + "\n".join(bad)


def test_model_doc_cross_references_resolve():
    """Inside docs/model.md every "§N" is one of its own sections (outside works are
    cited as "sec. N")."""
    text = MODEL_DOC.read_text(encoding="utf-8")
    sections = model_sections(text)
    refs = SECTION_REF.findall(text)
    assert refs, "docs/model.md has no cross-references to check"
    missing = sorted(set(refs) - sections)
    assert not missing, f"docs/model.md refers to missing section(s) {missing}"
