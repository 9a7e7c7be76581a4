"""Regenerate the generated sections of README.md and docs/sections/ from measured results (never typed by hand).

The sections are library code (:mod:`agents.benchmark.reports`); this script only runs them. Run
benchmarks/run_all.sh first (or the commands it lists). Usage: python benchmarks/update_readme.py [SECTION ...]
"""

from __future__ import annotations

import sys

from agents.benchmark.reports import sources, update

if __name__ == "__main__":
    for path in update(sys.argv[1:] or None):
        print(f"{path.relative_to(sources.ROOT)} updated")
