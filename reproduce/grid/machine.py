"""The machine a run was made on, as its record keeps it (``extra["machine"]``).

Runs of the same spec, seed and thread count give the same record on the same kind of machine,
but not always on another: another CPU (AVX2 against AVX-512, Intel against AMD, another AMD
generation) takes other MKL and ATen kernels, floats differ in the last bits and a run's discrete
choices drift from there. A record therefore says where it was made, so that two records that
differ can be told apart as two machines rather than a defect. The fields are read here
(``/proc/cpuinfo`` on Linux, ``platform``, the libraries' versions); none of them is part of a
run's identity (:class:`reproduce.grid.store.RunSpec`) or its cache: a record made elsewhere is
loaded like any other. ``tests/test_records_unchanged.py`` names its fixtures' machine the same
way.
"""

from __future__ import annotations

import platform
from typing import Any

__all__ = ["SIMD_FLAGS", "cpu_fields", "machine_info"]

# the CPU flags that choose the numerical kernels (x86); others are left out
SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512_vnni",
              "avx512_bf16", "amx_tile")
_CPU_KEYS = ("vendor_id", "model name", "cpu family", "model", "flags")


def cpu_fields(cpuinfo: str) -> dict[str, Any]:
    """The first processor's ``vendor_id``, ``model name``, ``cpu family`` and ``model`` in the
    text of ``/proc/cpuinfo``, and ``simd``: which of :data:`SIMD_FLAGS` its flags list, in that
    order (keys the text lacks are left out; ``simd`` is always there)."""
    info: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in _CPU_KEYS:
            info.setdefault(key, value)
    flags = set(info.pop("flags", "").split())
    return {**info, "simd": [f for f in SIMD_FLAGS if f in flags]}


def machine_info() -> dict[str, Any]:
    """What decides a record's last bits besides the code: the CPU (:func:`cpu_fields`, or
    ``platform.processor()`` where there is no ``/proc/cpuinfo``), torch's CPU capability (the
    kernels it dispatches to) and the versions of torch, numpy, scipy, mujoco and Python."""
    import mujoco
    import numpy
    import scipy
    import torch

    try:
        with open("/proc/cpuinfo") as fh:
            cpu = cpu_fields(fh.read())
    except OSError:
        cpu = {"model name": platform.processor(), "simd": []}
    return {**cpu, "torch_cpu": torch.backends.cpu.get_cpu_capability(),
            "torch": torch.__version__, "numpy": numpy.__version__, "scipy": scipy.__version__,
            "mujoco": mujoco.__version__, "python": platform.python_version()}
