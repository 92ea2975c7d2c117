"""The docs keep working: every ```python block of docs/*.md runs, every relative link of README.md and
docs/*.md points to a file that exists (and to a heading that exists, where it names one), and no Python
example hides behind another fence. The README's own examples: tests/test_readme.py. Opt-out markers:
tests/docs_blocks.py."""


import pytest
from docs_blocks import (
    DOCS,
    README,
    ROOT,
    anchors,
    doc_pages,
    github_slug,
    is_relative,
    links,
    mkdocs_slug,
    other_python_fences,
    python_blocks,
    run_block,
)

PAGES = doc_pages()
BLOCKS = [b for page in PAGES for b in python_blocks(page)]
FILES = [README, *PAGES]
MAX_OPT_OUTS = 3  # not-run markers across README and docs: keep them few, each with its reason


def test_docs_pages_exist():
    names = {p.name for p in PAGES}
    assert {"index.md", "results.md", "ablation_calibration.md", "limits_currents.md", "learned_agents.md",
            "speed.md", "rl_libraries.md", "design.md", "spec.md", "recipes.md"} <= names


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.name)
def test_docs_example_runs(block, capsys):
    run_block(block, capsys, "__docs__")


def test_opt_outs_are_few_and_give_a_reason():
    marked = [b for f in FILES for b in python_blocks(f) if b.marker]
    assert all(b.reason.strip() for b in marked), [b.name for b in marked if not b.reason.strip()]
    assert sum(b.marker == "not-run" for b in marked) <= MAX_OPT_OUTS


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_python_examples_use_the_python_fence(path):
    assert not other_python_fences(path), "write ```python so the tests run the example"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    bad = []
    for target in links(path):
        if not is_relative(target):
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            bad.append(f"{target}: no such file")
            continue
        if anchor and dest.suffix == ".md":
            # a page read on GitHub (the README, and docs/ pages from there) and on the MkDocs site
            if anchor not in anchors(dest, github_slug):
                bad.append(f"{target}: no heading with the GitHub anchor #{anchor}")
            elif dest.is_relative_to(DOCS) and anchor not in anchors(dest, mkdocs_slug):
                bad.append(f"{target}: no heading with the MkDocs anchor #{anchor}")
    assert not bad, f"{path.name}: " + "; ".join(bad)
