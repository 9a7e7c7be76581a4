"""Regenerate the generated sections of README.md and docs/sections/ from measured results (never typed by hand).

The sections are library code (:mod:`agents.benchmark.reports`); this script only runs them. Run
benchmarks/run_all.sh first (or the commands it lists). Usage: python benchmarks/update_readme.py [SECTION ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

from agents.benchmark.reports import update

ROOT = Path(__file__).resolve().parents[1]  # the checkout this script belongs to

if __name__ == "__main__":
    for path in update(ROOT, sys.argv[1:] or None):
        print(f"{path.relative_to(ROOT)} updated")
