"""Every Python example in docs/recipes.md runs as written, each in a fresh interpreter (what it registers
stays there)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECIPES = ROOT / "docs" / "recipes.md"
BLOCKS = re.findall(r"```python\n(.*?)```", RECIPES.read_text(), flags=re.S)


def test_three_recipes():
    titles = re.findall(r"^## (.+)$", RECIPES.read_text(), flags=re.M)
    assert titles == ["Add a controller", "Add a scenario", "Add an RL-library adapter"] and len(BLOCKS) == 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_recipe_runs(index, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", BLOCKS[index]], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip(), "each example prints what it shows"
