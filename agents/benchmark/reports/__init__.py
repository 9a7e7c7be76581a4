"""The generated sections of README.md and the docs pages, rebuilt from committed files only.

Each section is a function returning its markdown (:mod:`~agents.benchmark.reports.sections` for the leaderboards,
:mod:`~agents.benchmark.reports.measured` for the measured runs), from the data of
:mod:`~agents.benchmark.reports.findings`. :func:`update` writes them: the README's between its markers, the docs
pages' into ``docs/sections/<name>.md``, which the pages include (MyST ``{include}``). :func:`render` rebuilds
them from the committed copies alone, and ``tests/test_generated.py`` compares each with the committed text.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from agents.benchmark.reports import measured, sections, sources
from agents.benchmark.reports.sources import MissingSource

SECTIONS: dict[str, Callable[[], str | None]] = {
    "statistics_speed": measured.statistics_speed,
    "learners": measured.learners,
    "time_to_quality": measured.time_to_quality,
    "gain_search": measured.gain_search,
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
}
README_SECTIONS = ("excerpt", "third_party_excerpt")  # between markers in README.md; the rest: docs/sections/
CHECKED = tuple(SECTIONS)  # every section is rebuilt from committed files alone (tests/test_generated.py)


def generated_path(name: str) -> Path:
    """Where a docs section lives: ``docs/sections/<name>.md`` (its page includes it)."""
    return sources.DOCS / "sections" / f"{name}.md"


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- BEGIN generated:{name} -->\n).*?(<!-- END generated:{name} -->)", re.S)


def _build(name: str) -> str | None:
    body = SECTIONS[name]()
    if body is None:
        return None
    if name not in README_SECTIONS:  # included from docs/: figure paths relative to docs/
        body = body.replace("](docs/", "](")
    return body + "\n" if body else ""


def committed(name: str) -> str:
    """A section's committed text: between its markers in README.md, or its docs/sections/ file."""
    if name in README_SECTIONS:
        readme = (sources.ROOT / "README.md").read_text()
        m = _pattern(name).search(readme)
        if m is None:
            raise MissingSource(f"generated section {name!r}: README.md has no markers for it")
        return readme[m.end(1) : m.start(2)]
    path = generated_path(name)
    return path.read_text() if path.is_file() else ""


def render(names: tuple[str, ...] = CHECKED) -> dict[str, tuple[str, str]]:
    """For each section of ``names``: (its committed text, the text rebuilt from committed files alone)."""
    sources.STRICT = True
    try:
        return {name: (committed(name), _build(name) or "") for name in names}
    finally:
        sources.STRICT = False


def update(only: list[str] | None = None) -> list[Path]:
    """Regenerate the sections (``only``: just these); a section whose sources are absent is left as it is."""
    from agents.files import atomic_write_text

    changed = []
    readme_path = sources.ROOT / "README.md"
    readme = new = readme_path.read_text()
    for name in only or list(SECTIONS):
        if name not in SECTIONS:
            raise ValueError(f"section: expected one of {list(SECTIONS)}, got {name!r}")
        body = _build(name)
        if body is None:
            continue
        if name in README_SECTIONS:
            new = _pattern(name).sub(lambda m, body=body: m.group(1) + body + m.group(2), new)
        elif committed(name) != body:
            atomic_write_text(generated_path(name), body)
            changed.append(generated_path(name))
    if new != readme:
        atomic_write_text(readme_path, new)
        changed.append(readme_path)
    return changed


__all__ = ["CHECKED", "SECTIONS", "MissingSource", "render", "update"]
