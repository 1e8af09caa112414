"""The generated documents in docs/ are current: regenerated here, or their sources'
version checked. (docs/performance.md is machine-dependent and is not checked.)"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pamsim.docblocks import read_block
from pamsim.studies.reproduce import reproduce
from pamsim.studies.robustness import BLOCK, markdown, study
from pamsim.sweeps.points import code_version

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _numbers(doc):
    """The document without its timings (they depend on the machine)."""
    if isinstance(doc, dict):
        return {k: _numbers(v) for k, v in doc.items() if k != "wall_s"}
    if isinstance(doc, list):
        return [_numbers(v) for v in doc]
    return doc


def _close(a, b, path="") -> list[str]:
    if isinstance(a, dict):
        assert set(a) == set(b), path
        return [m for k in a for m in _close(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list):
        assert len(a) == len(b), path
        return [m for i, (x, y) in enumerate(zip(a, b, strict=True))
                for m in _close(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        return [] if abs(a - b) <= 1e-6 * max(1.0, abs(b)) else [f"{path}: {a} != {b}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


@pytest.mark.slow
def test_results_json_is_what_reproduce_writes(tmp_path):
    reproduce(tmp_path, workers=2, progress=False)
    fresh = json.loads((tmp_path / "results.json").read_text())
    committed = json.loads((DOCS / "results.json").read_text())
    assert _close(_numbers(fresh), _numbers(committed)) == [], \
        "docs/results.json is stale: run pamsim reproduce --out docs"
    ours = (tmp_path / "results.md").read_text().split("\n", 4)[4]
    theirs = (DOCS / "results.md").read_text().split("\n", 4)[4]
    assert ours == theirs, "docs/results.md is stale: run pamsim reproduce --out docs"


def test_the_robustness_table_of_the_derivation_is_current():
    assert read_block(DOCS / "derivation.md", BLOCK) == markdown(study()).strip(), \
        "docs/derivation.md is stale: run pamsim robustness --write docs/derivation.md"


def test_the_plant_evidence_is_current():
    from pamsim.calibration.evidence import EVIDENCE_BLOCK, evaluate, evidence_markdown

    assert read_block(DOCS / "plant.md", EVIDENCE_BLOCK) == evidence_markdown(evaluate()).strip(), \
        "docs/plant.md is stale: run pamsim plant fit --check --write docs/plant.md"


def test_the_sweep_reports_were_made_by_these_sources():
    """Re-running the three studies takes minutes; each block names the sources'
    version it was made with, which must be this code's."""
    text = (DOCS / "sweeps.md").read_text()
    versions = re.findall(r"sources ([0-9a-f]{12}) \(`pamsim\.sweeps\.points\.code_version`\)",
                          text)
    assert len(versions) == 3
    assert set(versions) == {code_version()}, \
        "docs/sweeps.md is stale: regenerate each study with pamsim sweep ... --doc docs/sweeps.md"
