"""MotionSkill on the fake backend: motions take backend time, their info comes back through
the yield, scripted failures fail the skill with motion_failed; and the moved names' old import
paths still work, with a DeprecationWarning."""

from __future__ import annotations

import importlib
import textwrap

import pytest
from py_trees.common import Status

from bt_gasket.backends.base import Grasp, MoveTo, Pose, PressUntil
from bt_gasket.backends.fake import FakeBackend
from bt_gasket.blackboard import FailureCode
from bt_gasket.executive import run_tree
from bt_gasket.skill import Motions, MotionSkill
from bt_gasket.tree import load_tree_string

HERE = __name__


class Probe(MotionSkill):
    """Move, grasp, press; keep what the press measured."""

    measured: list[dict[str, float]] = []  # noqa: RUF012 - shared with the test on purpose

    def motions(self) -> Motions:
        yield MoveTo(Pose(0.0, -0.4, 0.1, 0.0))
        yield Grasp()
        info = yield PressUntil(force_n=40.0)
        Probe.measured.append(info)

    def on_done(self) -> Status:
        self.feedback_message = "probed"
        return Status.SUCCESS


def run(backend: FakeBackend) -> tuple[str, str, int]:
    Probe.measured = []
    root = load_tree_string(textwrap.dedent(f"root: {{{HERE}:Probe: {{name: probe}}}}"),
                            trust=[HERE])
    result = run_tree(root, backend, period=0.1)
    return result.status, result.reason, result.ticks


def test_each_motion_takes_its_backend_time_and_its_info_comes_back_through_the_yield() -> None:
    backend = FakeBackend(motion_time=0.2, infos={"PressUntil": {"contact_z": 0.021}})
    status, _, ticks = run(backend)
    assert status == "SUCCESS"
    assert Probe.measured == [{"contact_z": 0.021}]
    assert [type(m).__name__ for m in backend.started] == ["MoveTo", "Grasp", "PressUntil"]
    assert ticks == 7  # 2 ticks of 0.1 s per motion, the next one starting in the same tick
    assert backend.tcp_pose() == Pose(0.0, -0.4, 0.1, 0.0)


def test_a_scripted_motion_failure_fails_the_skill_with_motion_failed() -> None:
    import py_trees

    backend = FakeBackend(failures={"Grasp": "the jaws closed on nothing"})
    status, reason, _ = run(backend)
    assert (status, reason) == ("FAILURE", "probe: the jaws closed on nothing")
    failure = py_trees.blackboard.Blackboard.storage["/last_failure"]
    assert failure.code is FailureCode.MOTION_FAILED
    assert Probe.measured == []  # the press never ran


def test_counters_come_from_the_observers() -> None:
    root = load_tree_string(textwrap.dedent(f"""
        root:
          retry:
            num_failures: 3
            child: {{{HERE}:Probe: {{name: probe}}}}
    """), trust=[HERE])
    backend = FakeBackend(failures={"Grasp": "missed"})
    result = run_tree(root, backend)
    assert result.counters == {"retries": 2, "recoveries": 0, "timeouts": 0, "skill_runs": 3,
                               "skill_failures": 3}


def test_last_info_still_works_with_a_deprecation_warning() -> None:
    skill = Probe(name="p")
    with pytest.warns(DeprecationWarning, match="info = yield motion"):
        assert skill.last_info == {}


@pytest.mark.parametrize(("module", "name", "new"), [
    ("bt_gasket.executive", "TickFrame", "bt_gasket.events"),
    ("bt_gasket.executive", "StatusChange", "bt_gasket.events"),
    ("bt_gasket.executive", "Observer", "bt_gasket.events"),
    ("bt_gasket.executive", "walk", "bt_gasket.events"),
    ("bt_gasket.view", "read_log", "bt_gasket.ticklog"),
    ("bt_gasket.view", "replay", "bt_gasket.ticklog"),
    ("bt_gasket.view", "JsonlLog", "bt_gasket.ticklog"),
    ("bt_gasket.view", "to_json", "bt_gasket.ticklog"),
    ("bt_gasket.view", "kind_of", "bt_gasket.events"),
    ("bt_gasket.skills.press", "LAST_PRESS", "bt_gasket.blackboard"),
    ("bt_gasket.skills.press", "PressResult", "bt_gasket.blackboard"),
    ("bt_gasket.skills.pick_place", "LAST_PLACE", "bt_gasket.blackboard"),
    ("bt_gasket.skills.pick_place", "PlaceResult", "bt_gasket.blackboard"),
])
def test_moved_names_keep_their_old_paths_for_a_release(module: str, name: str,
                                                        new: str) -> None:
    with pytest.warns(DeprecationWarning, match=f"moved to {new}.{name}"):
        old = getattr(importlib.import_module(module), name)
    assert old is getattr(importlib.import_module(new), name)


def test_an_unknown_name_is_still_an_attribute_error() -> None:
    import bt_gasket.view

    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        bt_gasket.view.nothing  # noqa: B018
