"""Bring your own controller: score any policy or controller on the suites without editing the package.

A third-party controller is named ``PATH.py:NAME`` (a file) or ``package.module:NAME`` (an importable module); from
Python it may also be the object itself (:func:`agents.benchmark.scoring.score`). ``NAME`` (dots allowed: ``NAME.attr``) is one
of, told apart in this order:

1. a **factory**: a class, or a function whose first parameter is named ``prior``. It is called as ``NAME(prior)``
   (the env's :class:`sj_gym.model.Prior`, never the truth) and must return an object with ``act(obs) -> action``
   for one observation and, optionally, ``reset()`` (called at each episode start) -- the protocol of
   :class:`agents.controllers.base.Controller`. Such an object flies one episode: in a batched suite the factory builds one
   object per episode (row), so state never mixes between episodes;
2. a **torch module** (``torch.nn.Module``, e.g. a CleanRL actor): called on ``torch.float32`` observations under
   ``torch.no_grad()``; its output is the action;
3. a **TorchRL policy** (a ``TensorDictModule``): called on a ``TensorDict`` with key ``"observation"``; it must
   write ``"action"``;
4. a **policy function** ``observation -> action``.

Observations are the env's float32 ``(16,)`` arrays, or ``(N, 16)`` batches when a whole suite runs as one batch
(the default); the action is six numbers in [-1, 1] per observation (``(6,)`` or ``(N, 6)``), clipped by the env.
A callable that takes only one observation still works: when a batch call raises or returns another shape, it is
called once per row from then on (correct, and slower: N calls per step; a one-line warning says so).

Every action is checked: shape, real dtype, finite values. A bad one, or a factory that raises, stops the run with one
line naming the controller, the suite, the episode and the step (:class:`ControllerError`); files already written
are complete, and nothing half-written is left behind.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from agents.controllers.base import Controller
from agents.errors import InputError
from sj_gym.model import N_ARRAYS

_MODULE = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*$")
_ATTR = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*$")
_OBJECTS: dict[str, Any] = {}  # python:<key> -> an object handed over from Python (agents.benchmark.scoring.score)
_LOADED: dict[tuple[str, str, float], Any] = {}  # (file or module, NAME, mtime) -> the object


class ControllerError(InputError):
    """A third-party controller that cannot be loaded, built or stepped; ``step`` (0-based) and ``row`` (the batch
    row, i.e. the suite episode of a batched run) say where, when known."""

    def __init__(self, message: str, step: int | None = None, row: int | None = None) -> None:
        super().__init__(message)
        self.message, self.step, self.row = message, step, row


def is_external(name: str) -> bool:
    """``PATH.py:NAME``, ``package.module:NAME`` or ``python:KEY`` (an object registered from Python)."""
    if name.startswith("python:"):
        return True
    source, sep, attr = name.rpartition(":")
    if not sep or not _ATTR.match(attr):
        return False
    return source.endswith(".py") or bool(_MODULE.match(source))


def register(obj: Any, key: str) -> str:
    """Hand an object (policy, factory, module) over under ``python:KEY``; returns that name."""
    _OBJECTS[key] = obj
    return f"python:{key}"


def load_object(name: str) -> Any:
    """The object a third-party name points at (imported once per file version)."""
    if name.startswith("python:"):
        key = name[len("python:") :]
        if key not in _OBJECTS:
            raise ControllerError(f"{name}: no object registered under {key!r}")
        return _OBJECTS[key]
    source, _, attr = name.rpartition(":")
    if source.endswith(".py"):
        path = Path(source).expanduser()
        if not path.is_file():
            raise ControllerError(f"{name}: file not found: {path}")
        cache_key = (str(path.resolve()), attr, path.stat().st_mtime)
        if cache_key not in _LOADED:
            module_name = f"sj_gym_external_{abs(hash(cache_key[0]))}"
            spec = importlib.util.spec_from_file_location(module_name, path)
            if spec is None or spec.loader is None:
                raise ControllerError(f"{name}: cannot import {path} as a Python file")
            module = importlib.util.module_from_spec(spec)
            sys.modules[module_name] = module  # dataclasses and pickling look the module up by name
            try:
                spec.loader.exec_module(module)
            except Exception as exc:  # the user's code: report whatever it raised, in one line
                sys.modules.pop(module_name, None)
                raise ControllerError(f"{name}: importing {path} raised {type(exc).__name__}: {exc}") from None
            _LOADED[cache_key] = module
        module = _LOADED[cache_key]
    else:
        try:
            module = importlib.import_module(source)
        except Exception as exc:
            raise ControllerError(f"{name}: cannot import module {source!r} ({type(exc).__name__}: {exc})") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ControllerError(f"{name}: {source} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def is_factory(obj: Any) -> bool:
    """A class, or a callable whose first parameter is named ``prior`` (see the module docstring)."""
    if inspect.isclass(obj):
        return True
    try:
        params = list(inspect.signature(obj).parameters)
    except (TypeError, ValueError):
        return False
    return bool(params) and params[0] == "prior"


def make_external(name: str, prior: Any, obj: Any = None) -> Controller:
    """The controller for ``name`` (or for ``obj`` itself), built from the prior only."""
    obj = load_object(name) if obj is None else obj
    if is_factory(obj):
        return FactoryController(name, obj, prior)
    policy = _torch_policy(obj)
    if policy is None:
        if not callable(obj):
            raise ControllerError(f"{name} is a {type(obj).__name__}: expected a policy function, a factory or a module")
        policy = obj
    return ExternalController(name, policy)


def _torch_policy(obj: Any) -> Any:
    """A numpy-in, numpy-out callable for a torch module or a TorchRL TensorDict policy; None for anything else."""
    torch = sys.modules.get("torch")
    if torch is None or not isinstance(obj, torch.nn.Module):
        return None
    in_keys = getattr(obj, "in_keys", None)
    if in_keys is not None and "observation" in [k if isinstance(k, str) else k[-1] for k in in_keys]:
        from tensordict import TensorDict

        def torchrl_policy(obs: np.ndarray) -> np.ndarray:
            x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
            with torch.no_grad():
                td = obj(TensorDict({"observation": x}, batch_size=x.shape[:-1]))
            if "action" not in td.keys():
                raise ControllerError("the TorchRL policy wrote no 'action' key")
            return td["action"].detach().cpu().numpy()

        return torchrl_policy

    def torch_policy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = obj(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
        return out.detach().cpu().numpy() if hasattr(out, "detach") else np.asarray(out)

    return torch_policy


class ExternalController(Controller):
    """A third-party policy behind the Controller interface, with every action checked (see the module docstring)."""

    def __init__(self, name: str, policy: Any) -> None:
        self.name = name
        self._policy = policy
        self._rows: bool | None = None  # None: not known yet whether it takes a batch; True: one call per row
        self._step = 0

    def reset(self, seed: int | None = None) -> None:
        self._step = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if obs.ndim == 1:
            action = self._call(obs, (N_ARRAYS,))
        elif self._rows:
            action = self._each_row(obs)
        else:
            action = self._batch(obs)
        self._check_finite(action)
        self._step += 1
        return action

    def _batch(self, obs: np.ndarray) -> np.ndarray:
        expected = (len(obs), N_ARRAYS)
        if self._rows is None:  # the first batch: does it take one?
            try:
                out = np.asarray(self._policy(obs))
                ok = out.shape == expected
            except Exception:
                ok = False
            if ok:
                self._rows = False
                return self._checked(out, expected)
            self._rows = True
            warnings.warn(
                f"controller {self.name}: takes one observation at a time; called once per row of the batch (slower)",
                stacklevel=2,
            )
            return self._each_row(obs)
        return self._call(obs, expected)

    def _each_row(self, obs: np.ndarray) -> np.ndarray:
        rows = []
        for i, o in enumerate(obs):
            try:
                rows.append(self._call(o, (N_ARRAYS,)))
            except ControllerError as exc:
                raise ControllerError(exc.message, step=exc.step, row=i) from None
        return np.stack(rows)

    def _call(self, obs: np.ndarray, expected: tuple[int, ...]) -> np.ndarray:
        try:
            out = self._policy(obs)
        except ControllerError as exc:
            raise ControllerError(exc.message, step=self._step) from None
        except Exception as exc:
            raise ControllerError(f"act raised {type(exc).__name__}: {exc}", step=self._step) from None
        return self._checked(out, expected)

    def _checked(self, out: Any, expected: tuple[int, ...]) -> np.ndarray:
        try:
            a = np.asarray(out)
        except Exception as exc:
            raise ControllerError(f"returned {type(out).__name__}, not an array ({exc})", step=self._step) from None
        if a.shape != expected:
            raise ControllerError(f"returned an action of shape {a.shape}, expected {expected}", step=self._step)
        if a.dtype.kind not in "fiu":
            raise ControllerError(f"returned an action of dtype {a.dtype}, expected real numbers", step=self._step)
        return a.astype(np.float64, copy=False)

    def _check_finite(self, a: np.ndarray) -> None:
        bad = ~np.isfinite(a)
        if bad.any():
            row = int(np.argwhere(bad)[0][0]) if a.ndim == 2 else None
            value = a[bad][0]
            raise ControllerError(f"returned a non-finite action ({value})", step=self._step, row=row)


class FactoryController(ExternalController):
    """A factory's objects behind the Controller interface: one object per episode (per row of a batch), each reset
    at its episode's start and called on its own observations only."""

    def __init__(self, name: str, factory: Any, prior: Any) -> None:
        super().__init__(name, None)
        self._factory, self._prior = factory, prior
        self._objects = [self._build()]  # built now: a factory that raises fails before any episode runs
        self._fresh = True

    def _build(self) -> Any:
        try:
            obj = self._factory(self._prior)
        except Exception as exc:
            raise ControllerError(f"its factory raised {type(exc).__name__}: {exc}") from None
        if not callable(getattr(obj, "act", None)):
            raise ControllerError(f"its factory returned {type(obj).__name__}, expected an object with act(obs)")
        return obj

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._fresh = True  # the objects are reset (or built) at the first act, when the batch size is known

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        rows = 1 if obs.ndim == 1 else len(obs)
        if self._fresh:
            while len(self._objects) < rows:
                try:
                    self._objects.append(self._build())
                except ControllerError as exc:
                    raise ControllerError(exc.message, row=len(self._objects)) from None  # the row it was for
            for obj in self._objects[:rows]:
                if callable(getattr(obj, "reset", None)):
                    try:
                        obj.reset()
                    except Exception as exc:
                        raise ControllerError(f"reset() raised {type(exc).__name__}: {exc}", step=0) from None
            self._fresh = False
        if obs.ndim == 1:
            self._policy = self._objects[0].act
            action = self._call(obs, (N_ARRAYS,))
        else:
            action = np.empty((rows, N_ARRAYS))
            for i, o in enumerate(obs):
                self._policy = self._objects[i].act
                try:
                    action[i] = self._call(o, (N_ARRAYS,))
                except ControllerError as exc:
                    raise ControllerError(exc.message, step=exc.step, row=i) from None
        self._check_finite(action)
        self._step += 1
        return action
