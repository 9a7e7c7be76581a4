"""The numeric environment a result was computed in, and what decides whether another machine reproduces it bit for bit.

The env, the paper's controller and the policies' forward passes use one order of IEEE operations on every CPU
(:mod:`sj_gym.portable`, :mod:`agents.learning.forward`, the numba kernel without fastmath). What still depends on the
machine is the math library: libm's ``exp``, ``log``, ``sin``, ``cos`` and ``tanh`` (glibc picks an FMA variant on
x86-64-v3 CPUs, Haswell and AMD Zen on, and another on older ones) and numpy's own versions of them. So a pinned
number is reproduced bit for bit wherever :func:`libm_fingerprint` equals the one recorded beside it, and to the
measured cross-CPU spread elsewhere (``docs/data/cross_cpu_spread.json``, ``benchmarks/bench_cross_cpu.py``).

:data:`EMULATIONS` are the environment variables that make this machine compute as another CPU family would (each
library's own CPU-dispatch switch); ``tests/test_cross_cpu.py`` reruns the pinned numbers under them.
"""

from __future__ import annotations

import hashlib
import math
import platform
import sys
from importlib import metadata
from typing import Any

import numpy as np

_AVX512 = "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
EMULATIONS: dict[str, dict[str, str]] = {
    # an AVX2 machine (x86-64-v3, e.g. AMD EPYC): BLAS, numpy, torch/MKL/oneDNN and numba without AVX-512
    "x86-64-v3": {
        "OPENBLAS_CORETYPE": "Haswell",
        "NPY_DISABLE_CPU_FEATURES": _AVX512,
        "ATEN_CPU_CAPABILITY": "avx2",
        "MKL_ENABLE_INSTRUCTIONS": "AVX2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
        "NUMBA_CPU_NAME": "haswell",
    },
    # an older machine (x86-64-v2, no AVX2 or FMA): glibc's non-FMA libm besides
    "x86-64-v2": {
        "OPENBLAS_CORETYPE": "Nehalem",
        "NPY_DISABLE_CPU_FEATURES": _AVX512 + " AVX2 FMA3 F16C AVX",
        "ATEN_CPU_CAPABILITY": "default",
        "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
        "ONEDNN_MAX_CPU_ISA": "SSE41",
        "NUMBA_CPU_NAME": "nehalem",
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA,-AVX2",
    },
}
_PACKAGES = (
    "numpy", "scipy", "numba", "llvmlite", "gymnasium", "torch", "stable-baselines3", "sb3-contrib",
    "sbx-rl", "jax", "jaxlib", "flax", "optax",  # an SBX learner's (the jax extra), where installed
)  # fmt: skip


def libm_fingerprint() -> str:
    """SHA-256 (12 hex digits) of libm's and numpy's exp, log, sin, cos and tanh on fixed arguments: equal on two
    machines, the pinned numbers reproduce bit for bit (see the module notes)."""
    x = np.linspace(-30.0, 30.0, 4001) + 1e-3 * np.sin(np.arange(4001.0))
    pos = np.abs(x) + 1e-3
    parts = [np.array([f(v) for v in x.tolist()]) for f in (math.exp, math.sin, math.cos, math.tanh)]
    parts += [np.array([math.log(v) for v in pos.tolist()]), np.exp(x), np.sin(x), np.cos(x), np.tanh(x), np.log(pos)]
    return hashlib.sha256(np.concatenate(parts).tobytes()).hexdigest()[:12]


def cpu_flags() -> list[str]:
    """The CPU features numpy detected and uses (its dispatch), e.g. AVX2, FMA3, AVX512F."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__  # numpy >= 2
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__

    return sorted(k for k, on in __cpu_features__.items() if on)


def numeric_environment() -> dict[str, Any]:
    """What a result's last bits depend on: libm's fingerprint, the CPU features, BLAS, the packages' versions and
    any emulation variable set. Written beside every pinned file and every run's config."""
    import os

    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = {k: blas.get(k) for k in ("name", "version")}
    except Exception:  # noqa: BLE001  (a numpy without the dict form: no BLAS record, not an error)
        blas = {}
    variables = sorted({k for env in EMULATIONS.values() for k in env})
    record = {
        "libm_fingerprint": libm_fingerprint(),
        "machine": platform.machine(),
        "python": sys.version.split()[0],
        "libc": "-".join(platform.libc_ver()),
        "cpu_flags": cpu_flags(),
        "numpy_blas": blas,
        "packages": versions,
        "emulation": {k: os.environ[k] for k in variables if k in os.environ},
    }
    if "torch" in sys.modules:  # a training run: the kernels torch dispatches to (not imported for the env's sake)
        record["torch_build"] = torch_build(sys.modules["torch"])
    return record


def torch_build(torch: Any) -> dict[str, Any]:
    """Torch's CPU dispatch level and the BLAS/oneDNN it was built with: what a network update's last bits depend on."""
    config = torch.__config__.show()
    keys = ("BLAS_INFO", "LAPACK_INFO", "USE_MKL", "USE_MKLDNN", "USE_OPENMP")
    build = {}
    for item in (part for line in config.splitlines() for part in line.split(",")):
        key, eq, value = item.partition("=")
        key = key.split()[-1] if key.split() else ""  # "- Build settings: BLAS_INFO" -> BLAS_INFO
        if eq and key in keys:
            build[key] = value.strip()
    return {
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
        "mkldnn": bool(torch.backends.mkldnn.is_available()),
        **build,
    }
