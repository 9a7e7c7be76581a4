"""Where and from what a result was made: the commit, its sj_gym version, the date, the machine and the numeric
environment. Recorded by every run that writes a committed file (the leaderboard, training, the benchmarks), so a
published number names what produced it."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]  # the checkout (a wheel has none: the commit is then "unknown")


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def commit() -> str:
    """The checkout's HEAD, with ``+dirty`` when tracked files differ from it; ``unknown`` outside a git checkout."""
    head = _git("rev-parse", "HEAD")
    if not head:
        return "unknown"
    return head + ("+dirty" if _git("status", "--porcelain", "--untracked-files=no") else "")


def bare(rev: str) -> str:
    """A recorded commit without its ``+dirty`` mark."""
    return rev.split("+")[0]


def _version(pyproject_text: str) -> str:
    import tomllib

    return tomllib.loads(pyproject_text)["project"]["version"]


def version_at(rev: str) -> str | None:
    """sj_gym's version at commit ``rev`` (its ``pyproject.toml``); None where the commit is not in this clone."""
    text = _git("show", f"{bare(rev)}:pyproject.toml")
    return None if text is None else _version(text)


def machine() -> dict[str, Any]:
    """The CPU model and core count (what a wall time was measured on)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def record() -> dict[str, Any]:
    """The whole provenance of a result made now, here."""
    from importlib.metadata import PackageNotFoundError, version

    from sj_gym.numeric_env import numeric_environment

    pyproject = ROOT / "pyproject.toml"  # the checkout's own version (an editable install's metadata can be older)
    if pyproject.is_file():
        sj_version = _version(pyproject.read_text())
    else:
        try:
            sj_version = version("sj-gym")
        except PackageNotFoundError:
            sj_version = "unknown"
    return {
        "commit": commit(),
        "sj_gym_version": sj_version,
        "date": time.strftime("%Y-%m-%d"),
        "machine": machine(),
        "numeric_environment": numeric_environment(),
    }


def last_commit(path: Path) -> str | None:
    """The commit that last changed ``path`` (10 hex digits); None outside a git checkout or for an untracked file."""
    try:
        rel = Path(path).resolve().relative_to(ROOT)
    except ValueError:  # not in this checkout (a copy elsewhere): no commit holds it
        return None
    rev = _git("log", "-1", "--format=%H", "--", str(rel))
    return rev[:10] if rev else None


def has_commit(rev: str | None) -> bool:
    """Whether commit ``rev`` (``+dirty`` allowed) is in this clone (a shallow clone may lack it)."""
    return bool(rev) and _git("cat-file", "-e", f"{bare(rev)}^{{commit}}") is not None


def changed_since(rev: str | None, paths: list[str]) -> list[str] | None:
    """Which of ``paths`` differ now (the working tree) from commit ``rev``; None where ``rev`` is not in this clone."""
    if not has_commit(rev):
        return None
    out = _git("diff", "--name-only", bare(rev), "--", *paths)
    return None if out is None else sorted(line for line in out.splitlines() if line)
