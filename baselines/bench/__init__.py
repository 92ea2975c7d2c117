"""The paper's Section 3.4 benchmark: paired episodes, Table 1 statistics, Fig. 8 batches, episode figures.

    from baselines.bench import main
    main(["--episodes", "10", "--out", "results/quick"])      # = python scripts/benchmark.py ...

One module per job; imports go one way
(runid <- spec, stats, report, atomic <- runner, log <- outdir, figures <- traces <- run):
  spec     PolicySpec, BenchmarkSpec, the command line, `--set` parsing (`parse_overrides`)
  runner   the episode job and the backends executing jobs (in-process, local process pool)
  runid    the run identity (config, policies and model hashes, version, code hash)
  outdir   one writer per OUT (lock), no silent overwrite, unwritable OUT in one line
  log      the resume log OUT/partial.jsonl (sealed, validated lines)
  stats    summaries (also over all episodes, bootstrap intervals), paired Wilcoxon tests, batch success
  ablation the `--ablation` variants of IPF, its table (ablation.md, results.json's `ablation`)
  calibrate  scripts/calibrate.py: Optuna over IPF's degree weights on calibration seeds
  report   the paper's numbers, ratios, timing, table.md
  traces   saved figure episodes, `record_episode` (stages and GIF frames)
  figures  the PNG figures (matplotlib; imported only when drawing)
  atomic   crash-safe file writes
  run      `run_benchmark`, `main`
  crossplay  `--targets A,B,...`: one run per target policy, crossplay.json / crossplay.md
  sweep    scripts/sweep.py: one config field over a grid and seeds
  render   scripts/render_episode.py: one episode at its stages, a GIF
  demo     `auv-hunt demo`: the env's demo episode played by IPF
"""

from __future__ import annotations

from .report import PAPER, PAPER_RATIO, format_table
from .run import main, run_benchmark
from .spec import BenchmarkSpec, PolicySpec, make_policy, parse_args, parse_literal, parse_overrides, parse_policies
from .stats import EPISODE_KEYS, batch_success, summarize, wilcoxon_table
from .traces import record_episode

__all__ = [
    "main", "run_benchmark", "BenchmarkSpec", "PolicySpec", "make_policy", "parse_args", "parse_literal",
    "parse_overrides", "parse_policies", "EPISODE_KEYS", "summarize", "wilcoxon_table", "batch_success",
    "PAPER", "PAPER_RATIO", "format_table", "record_episode",
]
