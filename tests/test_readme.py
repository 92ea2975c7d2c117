"""Every Python example in the README runs as written; the README stays a short guide with the CI's test command.

The examples of docs/*.md and the links of both: tests/test_docs.py (markers and parsing: tests/docs_blocks.py)."""

import re

import pytest
from docs_blocks import README, python_blocks, run_block

BLOCKS = python_blocks(README)
MAX_LINES = 450  # issue 22: a user guide of at most about 450 lines; the rest lives in docs/


def test_readme_has_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.name)
def test_readme_example_runs(block, capsys):
    run_block(block, capsys, "__readme__")


def test_readme_test_command_is_the_ci_one():
    text = README.read_text()
    block = re.search(r"<!-- test-command -->\n```bash\n(.*?)\n```\n<!-- /test-command -->", text, flags=re.S)
    assert block and block.group(1).startswith("python -m pytest")


def test_readme_is_short():
    n = len(README.read_text().splitlines())
    assert n <= MAX_LINES, f"README.md has {n} lines (at most {MAX_LINES}): move detail to a page under docs/"
