"""Typed script configs: a dataclass whose fields carry their help text, parsed by argparse.

One source of truth for defaults, ``--help`` and the config saved with a run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


def arg(default: Any, help: str) -> Any:  # noqa: A002 - mirrors argparse
    """A dataclass field with its ``--help`` text."""
    return dataclasses.field(default=default, metadata={"help": help})


def _parse_bool(text: str) -> bool:
    low = text.lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected a boolean (true/false), got {text!r}")


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is reported like every other CLI error: one ``error: ...`` line, exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(message)


def parse_config(cls: type[T], argv: list[str] | None = None, description: str | None = None) -> T:
    """Parse ``argv`` into an instance of dataclass ``cls``; every field becomes ``--field-name``."""
    parser = _Parser(description=description or cls.__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    types = {f.name: f.type for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        typ = types[f.name]
        typ = (
            typ
            if isinstance(typ, type)
            else {"int": int, "float": float, "str": str, "bool": bool}.get(str(typ).split(" ")[0], str)
        )
        kw: dict[str, Any] = {"default": f.default, "help": f.metadata.get("help", "")}
        kw["type"] = _parse_bool if typ is bool else typ
        if typ is bool:
            kw["nargs"] = "?"
            kw["const"] = True
        parser.add_argument("--" + f.name.replace("_", "-"), dest=f.name, **kw)
    ns = parser.parse_args(argv)
    return cls(**vars(ns))


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and rename: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


class CLIError(ValueError):
    """An error to report as one line and exit 2."""


def run_cli(main: Any, argv: list[str] | None = None) -> int:
    """Call ``main(argv)``; turn expected errors into one 'error: ...' line and exit status 2."""
    from gymnasium.error import Error as GymError

    try:
        main(argv)
    except (CLIError, ValueError, TypeError, GymError, FileNotFoundError, ImportError, json.JSONDecodeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def parse_env_kwargs(text: str, flag: str = "--env-kwargs") -> dict[str, Any]:
    """A JSON object of env keyword overrides (``--env-kwargs``)."""
    try:
        kw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CLIError(f"{flag}: expected a JSON object, got {text!r} ({exc.msg})") from None
    if not isinstance(kw, dict):
        raise CLIError(f"{flag}: expected a JSON object, got {type(kw).__name__}")
    return kw


def ensure_writable(out: Path, flag: str = "--out") -> None:
    """Fail before any work if ``out`` cannot be created or written."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test.{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise CLIError(f"{flag}: cannot write to {out} ({exc.strerror or exc})") from None


def reject_inapplicable(cfg: Any, names: list[str] | tuple[str, ...], why: str) -> None:
    """An option that does not apply is an error, not ignored: fail if any of ``names`` differs from its default."""
    for f in dataclasses.fields(cfg):
        if f.name in names and getattr(cfg, f.name) != f.default:
            flag = "--" + f.name.replace("_", "-")
            raise CLIError(f"{flag}: does not apply {why}; got {getattr(cfg, f.name)!r} (leave it at {f.default!r})")
