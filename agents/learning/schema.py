"""The hyperparameter schema's building blocks: a key's kind (what values it takes), and the key itself (name, kind,
what it means).

Every hyperparameter is declared once as a :class:`Key`: sj_gym's own in :class:`~agents.learning.hyperparams.TrainingSpec`'s
fields (their ``metadata``), each learner's in its :mod:`~agents.learning.algorithms` entry. Coercion, validation
(``<source>: <key> expected <kind>, got <value>``), the docs' key table and the help text all read the kinds, so a new
key is one declaration. Plain dataclasses, no schema library: importing this module costs what ``dataclasses`` does
(``benchmarks/bench_startup.py`` measures the command-line start-up).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from agents.errors import InputError


class HyperparameterError(InputError):
    """A hyperparameter file or value that cannot be used."""


class Invalid(ValueError):
    """A value its kind does not take (the caller names the source and the key)."""


def _is_number(val: Any) -> bool:
    return isinstance(val, (int, float)) and not isinstance(val, bool)


class Kind:
    """What one key takes. ``check`` returns the value as the spec holds it, or raises :class:`Invalid`; ``text`` is
    the expectation in an error message and in the docs' table."""

    text: str = "a value"

    def check(self, val: Any) -> Any:  # pragma: no cover - every kind overrides it
        raise NotImplementedError

    def __call__(self, val: Any, name: str, source: str) -> Any:
        try:
            return self.check(val)
        except Invalid:
            raise HyperparameterError(f"{source}: {name} expected {self.text}, got {val!r}") from None


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {hi:g}"
    return ""


def _inside(val: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    return (lo is None or (val > lo if lo_open else val >= lo)) and (hi is None or (val < hi if hi_open else val <= hi))


@dataclass(frozen=True)
class Int(Kind):
    """An int (a float with an integer value is taken as one) inside ``[lo, hi]``."""

    lo: int | None = None
    hi: int | None = None

    @property
    def text(self) -> str:  # type: ignore[override]
        return "an int" + _interval(self.lo, self.hi, False, False)

    def check(self, val: Any) -> int:
        if isinstance(val, float) and val.is_integer():
            val = int(val)
        if isinstance(val, bool) or not isinstance(val, int) or not _inside(val, self.lo, self.hi, False, False):
            raise Invalid
        return val


@dataclass(frozen=True)
class Number(Kind):
    """A finite number inside the interval; ``words`` also takes SB3's and rl-zoo3's strings: ``"lin"`` (a linear
    schedule ``lin_<x>``, x > 0) or ``"auto"`` (SAC's ``auto`` / ``auto_<initial>``). ``as_float``: held as a float
    (sj_gym's own keys); a learner's keep the file's value as SB3 gets it."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    words: str = ""
    as_float: bool = True

    @property
    def text(self) -> str:  # type: ignore[override]
        number = "a finite number" + _interval(self.lo, self.hi, self.lo_open, self.hi_open)
        return {"": number, "lin": f"{number} or 'lin_<number>'", "auto": f"{number}, 'auto' or 'auto_<number>'"}[self.words]

    def check(self, val: Any) -> Any:
        if isinstance(val, str) and self.words:
            head, sep, tail = val.partition("_")
            if (self.words == "auto" and val == "auto") or (head == self.words and sep and _positive_text(tail)):
                return val
            raise Invalid
        if not _is_number(val) or not math.isfinite(val):
            raise Invalid
        if not _inside(val, self.lo, self.hi, self.lo_open, self.hi_open):
            raise Invalid
        return float(val) if self.as_float else val


def _positive_text(text: str) -> bool:
    try:
        return float(text) > 0
    except ValueError:
        return False


@dataclass(frozen=True)
class Bool(Kind):
    text: str = "true or false"

    def check(self, val: Any) -> bool:
        if not isinstance(val, bool):
            raise Invalid
        return val


@dataclass(frozen=True)
class Text(Kind):
    text: str = "a string"

    def check(self, val: Any) -> str:
        if not isinstance(val, str):
            raise Invalid
        return val


@dataclass(frozen=True)
class Choice(Kind):
    options: tuple[Any, ...] = ()

    @property
    def text(self) -> str:  # type: ignore[override]
        return f"one of {list(self.options)}"

    def check(self, val: Any) -> Any:
        if isinstance(val, bool) or val not in self.options:
            raise Invalid
        return val


@dataclass(frozen=True)
class AnyMapping(Kind):
    """A mapping; ``off``: false (or null) is taken as "none" (VecNormalize's ``normalize: false``)."""

    off: bool = False

    @property
    def text(self) -> str:  # type: ignore[override]
        return "a mapping or false" if self.off else "a mapping"

    def check(self, val: Any) -> Any:
        if self.off and (val is False or val is None):
            return None
        if not isinstance(val, dict):
            raise Invalid
        return val


@dataclass(frozen=True)
class Divisors(Kind):
    """Null or a list of positive numbers (held as floats)."""

    text: str = "null or a list of positive numbers"

    def check(self, val: Any) -> Any:
        if val is None:
            return None
        if not isinstance(val, list) or not all(_is_number(x) and x > 0 for x in val):
            raise Invalid
        return [float(x) for x in val]


@dataclass(frozen=True)
class NumberOr(Kind):
    """Null, one of ``words``, or a number."""

    words: tuple[str, ...] = ()

    @property
    def text(self) -> str:  # type: ignore[override]
        return "null, " + ", ".join(repr(w) for w in self.words) + " or a number"

    def check(self, val: Any) -> Any:
        if val is None or val in self.words or (_is_number(val) and math.isfinite(val)):
            return val
        raise Invalid


@dataclass(frozen=True)
class Layers(Kind):
    """SB3's ``net_arch``: one list of layer widths for actor and critic, or ``{pi: [...], vf: [...]}`` (``pi: []``: a
    linear actor, the action an affine function of the observation)."""

    text: str = "a list of layer widths >= 1 or {pi: [...], vf: [...]} of them"

    def check(self, val: Any) -> Any:
        def layers(v: Any) -> bool:
            return isinstance(v, list) and all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in v)

        if layers(val) or (isinstance(val, dict) and set(val) == {"pi", "vf"} and all(map(layers, val.values()))):
            return val
        raise Invalid


@dataclass(frozen=True)
class Nested(Kind):
    """A mapping of its own keys (``policy_kwargs``, ``optimizer_kwargs``): each value checked by its key's kind,
    under the name ``<outer>.<inner>``; an unknown key is an error listing the known ones."""

    keys: tuple[Key, ...] = ()
    text: str = "a mapping"

    def __call__(self, val: Any, name: str, source: str) -> Any:
        if not isinstance(val, dict):
            raise HyperparameterError(f"{source}: {name} expected a mapping of {sorted(k.name for k in self.keys)}, got {val!r}")
        known = {k.name: k for k in self.keys}
        unknown = sorted(set(val) - set(known))
        if unknown:
            raise HyperparameterError(f"{source}: {name} has unknown key(s) {unknown}; expected some of {sorted(known)}")
        return {k: known[k].kind(v, f"{name}.{k}", source) for k, v in val.items()}


@dataclass(frozen=True)
class Key:
    """One hyperparameter: its name, its kind, and one line on what it does (the docs' table and the help text)."""

    name: str
    kind: Kind
    doc: str = ""
    default: Any = None


def merge(*groups: Mapping[str, Key] | tuple[Key, ...]) -> dict[str, Key]:
    """Key groups as one mapping, name -> key (later groups may not redeclare a name differently)."""
    out: dict[str, Key] = {}
    for group in groups:
        for key in group.values() if isinstance(group, Mapping) else group:
            if key.name in out and out[key.name] != key:
                raise ValueError(f"schema: {key.name!r} is declared twice, differently ({out[key.name]} and {key})")
            out[key.name] = key
    return out


def spec_field(default: Any, kind: Kind, doc: str, *, factory: bool = False) -> Any:
    """A :class:`~agents.learning.hyperparams.TrainingSpec` field with its kind and doc (``factory``: ``default`` is a
    zero-argument callable, as dataclasses need for a mutable default)."""
    meta = {"kind": kind, "doc": doc}
    return field(default_factory=default, metadata=meta) if factory else field(default=default, metadata=meta)


def table(rows: list[tuple[str, Key, str]]) -> str:
    """A markdown table of keys: (group, key, default as text) per row."""

    def cell(text: str) -> str:
        return text.replace("``", "`").replace("|", "\\|")

    lines = ["| key | takes | default | applies to | what it does |", "|---|---|---|---|---|"]
    for group, key, default in rows:
        lines.append(f"| `{key.name}` | {cell(key.kind.text)} | {default} | {group} | {cell(key.doc)} |")
    return "\n".join(lines) + "\n"
