"""Warm the local pool's fork server: import the code (skills included) once, as it is now.

Every trial process then starts warm and runs the code as it was when the batch started,
whatever is edited meanwhile.

The twin's module goes first: it picks MuJoCo's GL backend before MuJoCo is imported.
"""

from __future__ import annotations

from bt_gasket.tree.registry import default_registry

default_registry()  # imports every skill module now, in the fork server
