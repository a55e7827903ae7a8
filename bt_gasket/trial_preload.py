"""Imported once by the local pool's fork server, so every trial process starts warm and runs
the code (skills included) as it was when the batch started, whatever is edited meanwhile.

The twin's module goes first: it picks MuJoCo's GL backend before MuJoCo is imported.
"""

from __future__ import annotations

import bt_gasket.backends.mujoco.backend
import bt_gasket.evaluation.vision
import bt_gasket.executive
import bt_gasket.perception
import bt_gasket.trials  # noqa: F401
from bt_gasket.tree.registry import default_registry

default_registry()  # imports every skill module now, in the fork server
