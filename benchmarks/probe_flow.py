"""Following train()'s config through the calls: which project modules it visits, how often it comes back to a module
it had left and how often it climbs back to a higher layer, how often the algorithm is looked up and the CARE solved.

A code measure, not a timing: ``sys.setprofile`` records every call into ``sj_gym`` or ``agents`` one of whose
arguments is the run's config (``TrainConfig``) or its spec (``TrainingSpec``), during one tiny ``train.py`` run
(``python train.py --total-timesteps 512 ...``). The modules of those calls, in order, with repeats in a row
collapsed, are the flow. "Comes back" counts each entry into a module visited before (other than the one just
left); "climbs" counts each step to a module of a higher layer (``tests/test_architecture.py``'s ``LAYERS``).
Measure another checkout (e.g. the commit before issue 45, ``git worktree add /tmp/old 112157d``) with its code
first on the path:

    python benchmarks/probe_flow.py                         # this checkout
    PYTHONPATH=/tmp/old python benchmarks/probe_flow.py     # another one (this script, its code)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.append(str(REPO))  # tests.test_architecture's layers (after any PYTHONPATH: that checkout's code comes first)

from tests.test_architecture import layer_of  # noqa: E402


def flow(events: list[str]) -> dict:
    """The measures of a sequence of callee modules (see the module docstring)."""
    seq = [m for i, m in enumerate(events) if i == 0 or m != events[i - 1]]
    back = sum(1 for i, m in enumerate(seq) if m in seq[: max(i - 1, 0)] and seq[i - 1] != m)
    climbs = sum(1 for a, b in zip(seq, seq[1:], strict=False) if layer_of(b) > layer_of(a))
    return {"modules": len(set(seq)), "steps": len(seq), "comes_back": back, "climbs_back_up": climbs, "sequence": seq}


def main() -> None:
    import scipy.linalg

    import agents
    from agents.cli.commands import train_main
    from agents.config import TrainConfig
    from agents.learning import hyperparams

    followed = (TrainConfig, hyperparams.TrainingSpec)
    events: list[str] = []
    counts = {"algorithm_lookups": 0, "care_solves": 0}
    care = scipy.linalg.solve_continuous_are.__code__

    def profile(frame, event, arg) -> None:  # noqa: ANN001
        if event != "call":
            return
        if frame.f_code is care:
            counts["care_solves"] += 1
            return
        module = frame.f_globals.get("__name__", "")
        if not module.startswith(("agents", "sj_gym")):
            return
        code = frame.f_code
        if module == "agents.learning.algorithms" and code.co_name in ("algorithm", "get"):
            counts["algorithm_lookups"] += 1
        names = code.co_varnames[: code.co_argcount + code.co_kwonlyargcount]
        if any(isinstance(frame.f_locals.get(n), followed) for n in names):
            events.append(module)

    with tempfile.TemporaryDirectory() as tmp:
        argv = ["--total-timesteps", "512", "--env-kwargs", '{"duration": 2.0}', "--compare", "false"]
        argv += ["--run-dir", str(Path(tmp) / "run")]
        sys.setprofile(profile)
        try:
            train_main(argv)
        finally:
            sys.setprofile(None)
    out = {"checkout": str(Path(agents.__file__).resolve().parents[1]), **counts, **flow(events)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
