"""Sphinx configuration: furo + myst-parser, as Gymnasium's docs; the env cards generated from the env docstrings.

Build (warnings are errors, as in the tests): ``python -m sphinx -W -b html docs docs/_build``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS.parent))

import sj_gym  # noqa: E402

project = "sj-gym"
author = "The sj-gym developers"
copyright = "2026, The sj-gym developers"  # noqa: A001 - Sphinx's name
release = version = sj_gym.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc"]
source_suffix = {".md": "markdown"}
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
exclude_patterns = ["_build", "data", "sections", "Thumbs.db", ".DS_Store"]  # sections/: included by the pages
html_theme = "furo"
html_title = f"sj-gym {release}"
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}
suppress_warnings = ["myst.xref_missing"]  # code spans naming repository files are not links


def env_cards() -> str:
    """Each registered id's card: its env class docstring (the spec: Gymnasium's pendulum.py sections)."""
    import inspect

    from sj_gym.env import SyntheticJetEnv
    from sj_gym.vector import SyntheticJetVectorEnv

    parts = []
    for cls in (SyntheticJetEnv, SyntheticJetVectorEnv):
        doc = inspect.cleandoc(cls.__doc__ or "")
        parts.append(f"# `{cls.__module__}.{cls.__name__}`\n\n{doc}\n")
    ids = "\n".join(f"| `{i}` | `{s}` |" for i, s in sj_gym.ENV_IDS.items())
    return "| id | scenario |\n|---|---|\n" + ids + "\n\n" + "\n".join(parts)


def _escape_rst(app, what, name, obj, options, lines) -> None:  # noqa: ANN001
    """Docstrings write theta*, k3* and |x|: literal characters, not RST markup."""
    for i, line in enumerate(lines):
        pieces = re.split(r"(``.*?``|`[^`]*`_?|:\w+:`[^`]*`)", line)
        lines[i] = "".join(
            p if p.startswith((":", "`")) else re.sub(r"(?<![*\\])(?<!^)\*(?!\*)", r"\\*", p).replace("|", "\\|") for p in pieces
        )


def setup(app) -> None:  # noqa: ANN001
    gen = DOCS / "_generated"
    gen.mkdir(exist_ok=True)
    (gen / "env_cards.md").write_text(env_cards())
    from agents.learning.hyperparams import key_table  # the schema's own table: never typed here

    (gen / "hyperparameters.md").write_text(key_table())
    app.connect("autodoc-process-docstring", _escape_rst)
