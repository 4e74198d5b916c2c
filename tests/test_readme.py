"""The README's Python blocks run as written (from the repository's top folder, as a
user who cloned it would), and say what they claim."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S)


def test_the_readme_has_python_blocks() -> None:
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_a_readme_python_block_runs(k: int, monkeypatch, capsys) -> None:
    monkeypatch.chdir(REPO)
    scope: dict = {}
    exec(compile(BLOCKS[k], f"README.md python block {k + 1}", "exec"), scope)
    if "stream" in scope and "res" in scope:  # the stream's first sample is the batch's
        np.testing.assert_allclose(scope["phi"], scope["res"].phi[0], rtol=1e-9,
                                   atol=1e-9 * np.abs(scope["res"].phi).max())


def test_the_readme_is_at_most_20_kib() -> None:
    """One path explained once: the details live in docs/ (issue 20)."""
    assert len((REPO / "README.md").read_bytes()) <= 20 * 1024


@pytest.mark.parametrize("doc", ["README.md", *sorted(
    str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))])
def test_relative_links_lead_to_files(doc: str) -> None:
    """Every relative link of the README and of docs/*.md names a file that exists."""
    path = REPO / doc
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text()):
        if "://" in target or target.startswith("mailto:"):
            continue
        assert (path.parent / target).exists(), (doc, target)
