"""run_tree and `bt-gasket run`: the backend clock, advance after each tick, the time limit,
exceptions, Ctrl-C, a clean blackboard per run, and the counters."""

from __future__ import annotations

import signal
import textwrap
from typing import ClassVar

import py_trees
import pytest
from conftest import CliBackends, make_fake
from py_trees.common import Status
from test_executive_tree import HERE, Scripted, nodes_by_name

from bt_gasket.backends.fake import FakeBackend
from bt_gasket.cli import main
from bt_gasket.executive import run_tree
from bt_gasket.skill import Skill
from bt_gasket.tree import load_tree_string


class Explode(Skill):
    """Raise on the second update (a bug in a skill)."""

    def initialise(self) -> None:
        self.count = 0

    def update(self) -> Status:
        self.count += 1
        if self.count == 2:
            raise ZeroDivisionError("division by zero in the press controller")
        return Status.RUNNING


class Hold(Skill):
    """RUNNING forever; remembers how it was terminated."""

    READS: ClassVar = {"/probe": "read if present"}
    terminated: ClassVar[list[str]] = []

    def update(self) -> Status:
        self.feedback_message = f"holding, probe={self.read('/probe')}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        Hold.terminated.append(new_status.name)


class Broken(py_trees.behaviour.Behaviour):
    """A plain py_trees behaviour (not a Skill) whose update raises."""

    def update(self) -> Status:
        raise RuntimeError("not a skill, so nothing caught this")


@pytest.fixture(autouse=True)
def _ctrl_c_raises():
    """Ctrl-C as a terminal delivers it. A process started in the background by a shell
    (`cmd &`, nohup) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt
    handler: the Ctrl-C tests below would see nothing and fail, as they did under a nohup'd
    test run, though the executive is right to honour an ignored SIGINT."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


class InterruptingBackend(FakeBackend):
    """Raises SIGINT (a real Ctrl-C) in its own thread inside the nth advance.

    `raise_signal` targets the calling thread, so the handler runs before it returns; an
    `os.kill` of the process may be taken by any other thread that leaves SIGINT unblocked (a
    library's worker), and under load the main thread then ticks on before it sees it."""

    def __init__(self, at: int) -> None:
        super().__init__(summary={"alignment": 0.5})
        self.at = at

    def advance(self, dt: float) -> None:
        super().advance(dt)
        if len(self.advances) == self.at:
            signal.raise_signal(signal.SIGINT)


def tree(yaml_text: str) -> py_trees.behaviour.Behaviour:
    return load_tree_string(textwrap.dedent(yaml_text), file="run.yaml",
                            trust=[HERE, __name__])


def test_one_tick_per_period_and_advance_after_each_tick() -> None:
    root = tree(f"root: {{{HERE}:Scripted: {{script: [RUNNING, RUNNING, RUNNING, SUCCESS]}}}}")
    backend = make_fake()
    result = run_tree(root, backend, period=0.05)
    assert result.status == "SUCCESS" and result.reason == ""
    assert result.ticks == 4
    assert backend.advances == [0.05, 0.05, 0.05]  # none after the final tick
    assert result.backend_time == pytest.approx(0.15)
    assert result.summary == {"alignment": 0.5, "ticks_seen": 3, "motions": 0}
    assert backend.stops == 1  # always stopped at the end


def test_time_limit_is_backend_time_and_terminates_running_skills() -> None:
    Hold.terminated.clear()
    root = tree(f"root: {{{HERE.replace('tree', 'run')}:Hold: {{}}}}")
    backend = make_fake()
    result = run_tree(root, backend, period=0.02, time_limit=0.1)
    assert result.status == "TIMEOUT"
    assert result.ticks == 5  # t = 0, 0.02, 0.04, 0.06, 0.08
    assert result.backend_time == pytest.approx(0.1)
    assert "0.1 s of backend time" in result.reason
    assert Hold.terminated == ["INVALID"]
    assert backend.stops == 1
    assert result.exit_code == 1


def test_an_exception_in_a_skill_is_a_failure_with_its_reason() -> None:
    root = tree("root: {test_executive_run:Explode: {name: press}}")
    backend = make_fake()
    result = run_tree(root, backend)
    assert result.status == "FAILURE"
    assert result.ticks == 2
    assert result.reason == "press: ZeroDivisionError: division by zero in the press controller"
    failure = py_trees.blackboard.Blackboard.storage["/last_failure"]
    assert (failure.skill, failure.code, failure.time) == ("press", "exception", 0.02)
    assert backend.stops == 2  # once by the skill when it raised, once at the end


def test_a_skill_exception_can_be_retried() -> None:
    root = tree("root: {retry: {num_failures: 2, child: test_executive_run:Explode}}")
    result = run_tree(root, make_fake())
    assert result.status == "FAILURE"
    assert result.counters["retries"] == 1
    assert result.counters["skill_failures"] == 2


def test_an_exception_outside_skills_fails_the_run_without_raising() -> None:
    backend = make_fake()
    result = run_tree(tree("root: {sequence: {children: [test_executive_run:Broken]}}"), backend)
    assert result.status == "FAILURE"
    assert "RuntimeError in the tree: not a skill" in result.reason
    assert backend.stops == 1


def test_ctrl_c_interrupts_terminates_running_behaviours_and_stops_the_backend() -> None:
    root = tree(f"""
        root:
          parallel:
            policy: success_on_all
            children:
              - {HERE}:Scripted: {{name: a, script: [RUNNING]}}
              - {HERE}:Scripted: {{name: b, script: [RUNNING]}}
        """)
    backend = InterruptingBackend(at=3)
    result = run_tree(root, backend)
    assert result.status == "INTERRUPTED"
    assert result.exit_code == 130
    assert result.ticks == 3
    n = nodes_by_name(root)
    assert n["a"].terminations == ["INVALID"] and n["b"].terminations == ["INVALID"]
    assert root.status == Status.INVALID
    assert backend.stops == 1


def test_each_run_starts_from_a_clean_blackboard() -> None:
    first = tree(f"root: {{{HERE}:Probe: {{level: 3}}}}")
    run_tree(first, make_fake())
    assert py_trees.blackboard.Blackboard.storage["/probe"] == 3.0
    second = tree("root: {running_is_success: {child: test_executive_run:Hold}}")
    run_tree(second, make_fake())
    assert "/probe" not in py_trees.blackboard.Blackboard.storage
    assert second.children[0].feedback_message == "holding, probe=None"


def test_a_tree_can_run_twice() -> None:
    root = tree(f"root: {{retry: {{num_failures: 3, child: {{{HERE}:Scripted: "
                f"{{name: x, script: [FAILURE, SUCCESS]}}}}}}}}")
    first = run_tree(root, make_fake())
    second = run_tree(root, make_fake())
    assert (first.status, first.counters["retries"]) == ("SUCCESS", 1)
    assert (second.status, second.counters["retries"]) == ("SUCCESS", 0)


def test_counters_report_retries_recoveries_and_skill_runs() -> None:
    root = tree(f"""
        root:
          sequence:
            children:
              - retry: {{num_failures: 3, child: {{{HERE}:Scripted: {{script: [FAILURE, FAILURE,
                SUCCESS]}}}}}}
              - recovery:
                  number_of_retries: 2
                  children:
                    - {HERE}:Scripted: {{script: [FAILURE, FAILURE, SUCCESS]}}
                    - {HERE}:Probe: {{}}
        """)
    result = run_tree(root, make_fake())
    assert result.status == "SUCCESS"
    assert result.counters["retries"] == 2
    assert result.counters["recoveries"] == 2
    assert result.counters["skill_runs"] == 2  # the two Probe runs (Scripted is no Skill)


def test_setup_failures_are_reported() -> None:
    class NoSetup(Scripted):
        def setup(self, **kwargs: object) -> None:
            raise ConnectionError("gripper not found")

    result = run_tree(NoSetup(name="grip"), make_fake())
    assert result.status == "FAILURE"
    assert result.reason == "setup of grip failed: ConnectionError: gripper not found"
    assert result.ticks == 0


def test_period_must_be_positive() -> None:
    with pytest.raises(ValueError, match="period must be > 0"):
        run_tree(Scripted(), make_fake(), period=0)


@pytest.fixture
def fake_backend(cli_backends: CliBackends) -> list[FakeBackend]:
    """`bt-gasket run` handing out InterruptingBackends (never interrupting unless told)."""
    cli_backends.make = lambda: InterruptingBackend(at=10**9)
    return cli_backends.made


def test_run_command_prints_the_outcome_and_every_summary_item(tmp_path, capsys, fake_backend):
    path = tmp_path / "t.yaml"
    path.write_text(f"root: {{{HERE}:Scripted: {{script: [RUNNING, SUCCESS]}}}}\n")
    assert main(["run", str(path), "--trust", HERE, "--no-live", "--period", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "SUCCESS: 2 ticks, 0.10 s backend time" in out
    assert "  alignment: 0.5\n" in out and "  ticks_seen: 1\n" in out
    assert "counters: retries=0" in out
    assert fake_backend[0].closed


def test_run_command_exits_130_on_ctrl_c(tmp_path, capsys, fake_backend, cli_backends):
    path = tmp_path / "t.yaml"
    path.write_text(f"root: {{{HERE}:Scripted: {{script: [RUNNING]}}}}\n")
    cli_backends.make = lambda: InterruptingBackend(at=2)
    assert main(["run", str(path), "--trust", HERE, "--no-live"]) == 130
    out = capsys.readouterr().out
    assert "INTERRUPTED: 2 ticks" in out and "reason: interrupted (Ctrl-C)" in out
    assert fake_backend[0].stops == 1 and fake_backend[0].closed


def test_run_command_timeout_exits_1(tmp_path, capsys, fake_backend):
    path = tmp_path / "t.yaml"
    path.write_text(f"root: {{{HERE}:Scripted: {{script: [RUNNING]}}}}\n")
    assert main(["run", str(path), "--trust", HERE, "--no-live", "--time-limit", "1"]) == 1
    assert "TIMEOUT: 50 ticks, 1.00 s backend time" in capsys.readouterr().out


@pytest.mark.parametrize("flag", [["--period", "0"], ["--time-limit", "-5"]])
def test_run_command_rejects_bad_numbers(tmp_path, capsys, fake_backend, flag):
    path = tmp_path / "t.yaml"
    path.write_text(f"root: {HERE}:Scripted\n")
    assert main(["run", str(path), *flag]) == 2
    assert "must be > 0" in capsys.readouterr().err
    assert fake_backend == []


def test_run_command_reports_a_bad_tree_before_starting_a_backend(tmp_path, capsys, fake_backend):
    path = tmp_path / "t.yaml"
    path.write_text("root: {sequence: {children: [nope]}}\n")
    assert main(["run", str(path)]) == 2
    assert "t.yaml:1:30: unknown node type 'nope'" in capsys.readouterr().err
    assert fake_backend == []


def test_a_broken_view_does_not_stop_the_run() -> None:
    class Broken:
        def start(self, root: object, nodes: object) -> None:
            pass

        def tick(self, frame: object) -> None:
            raise OSError("No space left on device")

        def end(self, result: object) -> None:
            pass

    root = tree(f"root: {{{HERE}:Scripted: {{script: [RUNNING, SUCCESS]}}}}")
    result = run_tree(root, make_fake(), view=Broken())
    assert result.status == "SUCCESS" and result.ticks == 2
    assert result.reason == "Broken stopped: OSError: No space left on device"
