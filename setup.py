"""Build of the native parts (``workers._kernel``, ``site_abs.sim._des``, ``site_abs.sim._nearest``); all metadata lives in pyproject.toml."""

import os
import sys

from setuptools import Extension, setup


def _mujoco_include() -> str:
    """MuJoCo's C headers, shipped in the ``mujoco`` wheel (a build requirement in pyproject.toml, pinned to the
    runtime version: ``workers._kernel`` reads ``mjData`` fields and calls the loaded library's ``mj_step``)."""
    import mujoco

    path = os.path.join(os.path.dirname(mujoco.__file__), "include")
    if not os.path.isfile(os.path.join(path, "mujoco", "mujoco.h")):
        raise RuntimeError(f"MuJoCo's headers are not at {path}; install mujoco==4.0.1 (pyproject.toml pins it)")
    return path


# No FMA contraction: the float64 arithmetic stays operation-for-operation what the C states, so the
# native parts give the same numbers as the Python code they stand in for.
_FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(ext_modules=[
    Extension("workers._kernel", ["workers/_kernel.c"], include_dirs=[_mujoco_include()],
              extra_compile_args=_FLAGS + ([] if sys.platform == "win32" else ["-pthread"]),
              extra_link_args=[] if sys.platform == "win32" else ["-pthread"]),
    Extension("site_abs.sim._des", ["site_abs/sim/_des.c", "site_abs/sim/_des_setup.c"], depends=["site_abs/sim/_des.h"],
              extra_compile_args=_FLAGS),
    Extension("site_abs.sim._nearest", ["site_abs/sim/_nearest.c"], extra_compile_args=_FLAGS),
])
