"""What the docs tests read from the Markdown files: the Python examples, the links and the headings' anchors.

A ```python block runs in the tests unless a marker comment stands on the line right before it:
`<!-- not-run: REASON -->` skips it (for blocks that need Ray/RLlib or a long training; keep them few, each with
its reason), `<!-- needs: MODULE -->` runs it only where MODULE imports (an optional extra, e.g. torchrl).
"""

from __future__ import annotations

import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"

_BLOCK = re.compile(r"(?:^<!--\s*(not-run|needs):\s*(.*?)\s*-->\n)?^```python\n(.*?)^```", re.S | re.M)
_FENCE = re.compile(r"^\s*```.*?^\s*```", re.S | re.M)
_INLINE_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.M)


@dataclass(frozen=True)
class Block:
    path: Path
    index: int  # the block's number in its file, from 0
    line: int
    code: str
    marker: str | None  # "not-run" or "needs"
    reason: str

    @property
    def name(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def doc_pages() -> list[Path]:
    return sorted(DOCS.glob("*.md"))


def python_blocks(path: Path) -> list[Block]:
    text = path.read_text()
    return [Block(path, i, text.count("\n", 0, m.start(3)), m.group(3), m.group(1), m.group(2) or "")
            for i, m in enumerate(_BLOCK.finditer(text))]


def other_python_fences(path: Path) -> list[str]:
    """Fences that look like Python but are not ```python (a block the tests would silently not run)."""
    return re.findall(r"^\s*```\s*(py|python3|pycon|ipython|Python)\s*$", path.read_text(), flags=re.M)


def _prose(text: str) -> str:
    return _INLINE_CODE.sub("", _FENCE.sub("", text))


def links(path: Path) -> list[str]:
    """The link and image targets of a Markdown file, outside code."""
    return _LINK.findall(_prose(path.read_text()))


def is_relative(target: str) -> bool:
    return not re.match(r"^[a-z][a-z0-9+.-]*:", target, flags=re.I) and not target.startswith("//")


def _plain(heading: str) -> str:
    heading = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    return heading.replace("`", "").replace("*", "")


def github_slug(heading: str) -> str:
    return re.sub(r"[^\w\- ]", "", _plain(heading).strip().lower()).replace(" ", "-")


def mkdocs_slug(heading: str) -> str:
    """Python-Markdown's toc slugify (MkDocs' default)."""
    value = re.sub(r"[^\w\s-]", "", _plain(heading)).strip().lower()
    return re.sub(r"[-\s]+", "-", value)


def anchors(path: Path, slug) -> set[str]:
    out: set[str] = set()
    seen: dict[str, int] = {}
    sep = "-" if slug is github_slug else "_"
    for _, title in _HEADING.findall(_FENCE.sub("", path.read_text())):
        base = slug(title)
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}{sep}{n}")
    return out


def run_block(block: Block, capsys, module: str) -> None:
    """Run one example as `module` (skipped when marked not-run, or when the module it needs is missing);
    it must print what it shows."""
    import pytest

    if block.marker == "not-run":
        pytest.skip(f"marked not-run: {block.reason}")
    if block.marker == "needs" and importlib.util.find_spec(block.reason) is None:
        pytest.skip(f"needs {block.reason}")
    exec(compile(block.code, block.name, "exec"), {"__name__": module})
    assert capsys.readouterr().out.strip(), "each example prints what it shows"
