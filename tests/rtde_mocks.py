"""Autospec mocks of ur_rtde's three interfaces, each method driven by one simulated robot.

`create_autospec` of the real ur_rtde 1.6 classes means a misspelt command or a wrong
argument count fails as it would on the robot; the simulated robot (a DryRunRobot) answers
every method it has, so the backend sees a plausible arm.
"""

from __future__ import annotations

from typing import Any
from unittest import mock

import rtde_control
import rtde_io
import rtde_receive


def driven_mocks(sim: Any) -> list[mock.Mock]:
    """[control, receive, io] mocks whose methods call the same-named methods of `sim`."""
    mocks = []
    for cls in (rtde_control.RTDEControlInterface, rtde_receive.RTDEReceiveInterface,
                rtde_io.RTDEIOInterface):
        m = mock.create_autospec(cls, instance=True)
        for name in dir(cls):
            if not name.startswith("_") and hasattr(sim, name):
                getattr(m, name).side_effect = getattr(sim, name)
        mocks.append(m)
    return mocks
