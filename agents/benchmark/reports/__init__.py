"""The generated sections of README.md and the docs pages, rebuilt from committed files only.

Each section is a function returning its markdown (:mod:`~agents.benchmark.reports.sections` for the leaderboards,
:mod:`~agents.benchmark.reports.measured` for the measured runs), from the data of
:mod:`~agents.benchmark.reports.findings`. :func:`update` writes them: the README's between its markers, the docs
pages' into ``docs/sections/<name>.md``, which the pages include (MyST ``{include}``). :func:`render` rebuilds
them from the committed copies alone, and ``tests/test_generated.py`` compares each with the committed text. Both
take the checkout they read (``root``); the sections read through a :class:`~agents.benchmark.reports.sources.Sources`,
which never writes.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from agents.benchmark.reports import measured, sections
from agents.benchmark.reports.sources import MissingSource, Sources

SECTIONS: dict[str, Callable[[Sources], str | None]] = {
    "statistics_speed": measured.statistics_speed,
    "learners": measured.learners,
    "time_to_quality": measured.time_to_quality,
    "gain_search": measured.gain_search,
    "gain_tuning": measured.gain_tuning,
    "jax_ppo": measured.jax_ppo,
    "premise": measured.premise,
    "ood": sections.ood,
    "third_party": sections.third_party,
    "reproduction": measured.reproduction,
    "ppo": measured.ppo,
    "sweep": measured.sweep,
    "benchmarks": measured.benchmarks,
    "leaderboard": sections.leaderboard,
    "seeds": sections.seeds,
    "excerpt": sections.excerpt,
    "third_party_excerpt": sections.third_party_excerpt,
    "frontier": sections.frontier,  # the README's and, the same text, the benchmark page's
    "frontier_page": sections.frontier,
}
README_SECTIONS = ("excerpt", "frontier", "third_party_excerpt")  # between markers in README.md; the rest: docs/sections/
CHECKED = tuple(SECTIONS)  # every section is rebuilt from committed files alone (tests/test_generated.py)


def generated_path(root: Path, name: str) -> Path:
    """Where a docs section lives: ``docs/sections/<name>.md`` (its page includes it)."""
    return root / "docs" / "sections" / f"{name}.md"


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- BEGIN generated:{name} -->\n).*?(<!-- END generated:{name} -->)", re.S)


def _build(src: Sources, name: str) -> str | None:
    body = SECTIONS[name](src)
    if body is None:
        return None
    if name not in README_SECTIONS:  # included from docs/: figure paths relative to docs/
        body = body.replace("](docs/", "](")
    return body + "\n" if body else ""


def committed(root: Path, name: str) -> str:
    """A section's committed text: between its markers in README.md, or its docs/sections/ file."""
    if name in README_SECTIONS:
        readme = (root / "README.md").read_text()
        m = _pattern(name).search(readme)
        if m is None:
            raise MissingSource(f"generated section {name!r}: README.md has no markers for it")
        return readme[m.end(1) : m.start(2)]
    path = generated_path(root, name)
    return path.read_text() if path.is_file() else ""


def render(root: Path, names: tuple[str, ...] = CHECKED, src: Sources | None = None) -> dict[str, tuple[str, str]]:
    """For each section of ``names``: (its committed text, the text rebuilt from the committed files of checkout
    ``root`` alone). ``src``: the reader to use (its ``read`` set then tells which files the sections read)."""
    src = src or Sources(root)
    if src.refresh:
        raise ValueError("render: expected a Sources that reads the committed copies only (refresh=False)")
    return {name: (committed(root, name), _build(src, name) or "") for name in names}


def update(root: Path, only: list[str] | None = None) -> list[Path]:
    """Regenerate the sections of checkout ``root`` (``only``: just these) from its fresh results where a run left
    them: first every section is built (reading only), then the copies and figures are written, then the sections;
    a section whose sources are absent is left as it is."""
    from agents.files import atomic_write_text

    for name in only or ():
        if name not in SECTIONS:
            raise ValueError(f"section: expected one of {list(SECTIONS)}, got {name!r}")
    src = Sources(root, refresh=True)
    bodies = {name: _build(src, name) for name in only or list(SECTIONS)}
    changed = src.write()
    readme_path = root / "README.md"
    readme = new = readme_path.read_text()
    for name, body in bodies.items():
        if body is None:
            continue
        if name in README_SECTIONS:
            new = _pattern(name).sub(lambda m, body=body: m.group(1) + body + m.group(2), new)
        elif committed(root, name) != body:
            atomic_write_text(generated_path(root, name), body)
            changed.append(generated_path(root, name))
    if new != readme:
        atomic_write_text(readme_path, new)
        changed.append(readme_path)
    return changed


__all__ = ["CHECKED", "SECTIONS", "MissingSource", "Sources", "render", "update"]
