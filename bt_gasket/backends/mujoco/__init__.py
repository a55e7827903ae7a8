"""The MuJoCo digital twin: `from bt_gasket.backends.mujoco import MujocoBackend`.

Imported lazily, so that `bt-gasket --help` and the argparse-only options module do not load
MuJoCo. MuJoCo picks its GL backend when it is first imported, and every module of the twin
imports it through this package, so the headless EGL default is set here, and only when the
user chose none (MUJOCO_GL=glfw for a desktop viewer, osmesa...): robot users never touch it.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

os.environ.setdefault("MUJOCO_GL", "egl")

if TYPE_CHECKING:
    from bt_gasket.backends.mujoco.backend import MujocoBackend, Truth

__all__ = ["MujocoBackend", "Truth"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from bt_gasket.backends.mujoco import backend

        return getattr(backend, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
