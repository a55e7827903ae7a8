"""Which policy a skill or the env runs: a registered stub by name, or a trained policy.

Importing this module needs no torch: a stub (any object with the `Policy` shape) can be
registered and run in a tree where the `learn` extra is not installed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np

from bt_gasket.errors import ConfigError


class Policy(Protocol):
    """What the skill and the env need of a policy: its windows and `predict`."""

    # read-only: a plain attribute or a property (TrainedPolicy's) both fit
    @property
    def n_obs_steps(self) -> int: ...

    @property
    def n_action_steps(self) -> int: ...

    @property
    def obs(self) -> str:
        """"image" or "lowdim": which observations predict needs."""
        ...

    def predict(self, history: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray:
        """n_obs_steps observations (oldest first; keys image, state, env) -> (horizon, 5)
        actions; rows [n_obs_steps - 1, n_obs_steps - 1 + n_action_steps) are executed."""
        ...


_STUBS: dict[str, Callable[[], Policy]] = {}


def register_policy(name: str, factory: Callable[[], Policy]) -> None:
    """Make `policy: stub:NAME` build factory() (tests, scripted baselines)."""
    _STUBS[name] = factory


def load_policy(spec: str) -> Policy:
    """A registered stub (`stub:NAME`) or a trained policy folder or policy.pt file."""
    if spec.startswith("stub:"):
        name = spec[5:]
        if name not in _STUBS:
            raise ConfigError(f"no stub policy {name!r} registered; known: {sorted(_STUBS)}")
        return _STUBS[name]()
    try:
        from bt_gasket.learning.policy import TrainedPolicy, load_model
    except ImportError:
        raise ConfigError("a trained policy needs torch: pip install -e '.[learn]'") from None
    return TrainedPolicy(load_model(spec))
