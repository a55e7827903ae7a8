"""The base of every leaf skill: declared params, declared blackboard I/O, injected backend.

Lifecycle as py_trees means it: `__init__` takes configuration only; `setup(backend=...)`
injects the twin or the robot (py_trees passes setup kwargs down the tree); `initialise`
starts a round of work; `update` polls without blocking; `terminate(INVALID)` cancels.
`MotionSkill` adds BehaviorTree.CPP's StatefulActionNode shape (on_start / on_running /
on_halted) over one backend motion at a time; a motion's result comes back into the skill's
generator as the value of its `yield` (`info = yield PressUntil(...)`).
"""

from __future__ import annotations

import warnings
from collections.abc import Generator, Iterator, Mapping
from typing import Any, ClassVar, TypeAlias

import py_trees
from py_trees.common import Access, Status
from pydantic import BaseModel, ConfigDict

from bt_gasket import blackboard as bb
from bt_gasket.backends.base import Backend, Motion, MotionHandle
from bt_gasket.blackboard import FailureCode, failure_code

# what MotionSkill.motions returns: it yields motions and is sent each finished one's info
Motions: TypeAlias = Generator[Motion, dict[str, Any], None]


class NoParams(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Skill(py_trees.behaviour.Behaviour):
    """A registered leaf. Subclasses set Params, READS, WRITES and a one-line docstring.

    A subclass also annotates `params: Params`, so a type checker knows the fields of the
    model that `__init__` validates.
    """

    skill_name: ClassVar[str | None] = None  # tag in tree files; default: snake_case of class
    Params: ClassVar[type[BaseModel]] = NoParams
    READS: ClassVar[Mapping[str, str]] = {}
    WRITES: ClassVar[Mapping[str, str]] = {}

    def __init__(
        self,
        name: str | None = None,
        params: BaseModel | Mapping[str, Any] | None = None,
        remap: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(name=name or type(self).__name__)
        if params is None:
            params = {}
        self.params: BaseModel = (params if isinstance(params, BaseModel)
                                  else self.Params(**params))
        self.backend: Backend | None = None
        self.remap = dict(remap or {})
        self.blackboard = self.attach_blackboard_client(name=self.name)
        for key in self.READS:
            self.blackboard.register_key(key, access=Access.READ, remap_to=self.remap.get(key))
        for key in {*self.WRITES, bb.LAST_FAILURE}:
            self.blackboard.register_key(key, access=Access.WRITE, remap_to=self.remap.get(key))

    # --- lifecycle -------------------------------------------------------------------------

    def setup(self, **kwargs: Any) -> None:
        backend = kwargs.get("backend")
        if backend is not None:
            self.backend = backend

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' tick; an exception in update() becomes FAILURE with the reason on
        /last_failure, and the backend is stopped."""
        try:
            yield from super().tick()
        except Exception as exc:  # a skill must never crash the tree
            self.fail(f"{type(exc).__name__}: {exc}",
                      code=FailureCode(getattr(exc, "failure_code", FailureCode.EXCEPTION)))
            if self.backend is not None:
                self.backend.stop()  # the skill's motion is in an unknown state: halt it
            self.stop(Status.FAILURE)
            yield self

    # --- helpers ---------------------------------------------------------------------------

    def read(self, key: str, default: Any = None) -> Any:
        """The value at key, or default when nothing was written yet."""
        name = key.lstrip("/")
        return self.blackboard.get(name) if self.blackboard.exists(name) else default

    def perceived(self, key: str) -> Any:
        """The estimate at key (/channel, /gasket); ValueError, which the tick turns into
        this skill's FAILURE, when nothing was perceived yet."""
        value = self.read(key)
        if value is None:
            raise ValueError(f"no {key}: run perceive first")
        return value

    def write(self, key: str, value: Any) -> None:
        self.blackboard.set(key.lstrip("/"), value, overwrite=True)

    def now(self) -> float:
        return self.backend.clock.now() if self.backend is not None else 0.0

    def fail(self, reason: str, code: FailureCode = FailureCode.UNSPECIFIED) -> Status:
        """Record why on /last_failure and in the feedback message; return FAILURE.

        A code given as a plain string must still be a FailureCode's value (ValueError
        otherwise), so a recovery's `failure_is` can always match it.
        """
        self.feedback_message = reason
        self.write(bb.LAST_FAILURE, bb.Failure(skill=self.name, reason=reason, time=self.now(),
                                               code=failure_code(code)))
        return Status.FAILURE

    def require_backend(self) -> Backend:
        if self.backend is None:
            raise RuntimeError(f"skill {self.name!r} has no backend: call tree.setup(backend=...)")
        return self.backend

    @classmethod
    def summary(cls) -> str:
        """The first line of the docstring, for `bt-gasket skills`."""
        doc = (cls.__doc__ or "").strip()
        return doc.splitlines()[0] if doc else ""


class MotionSkill(Skill):
    """A skill that runs one or more backend motions in sequence, RUNNING across ticks.

    Subclasses implement `motions()`, a generator that yields Motion objects; each yield
    returns the finished motion's `info` (`info = yield PressUntil(...)`, e.g. its contact
    height). `on_done` may be overridden to verify once every motion succeeded.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.handle: MotionHandle | None = None
        self._plan: Iterator[Motion] | None = None
        self._info: dict[str, Any] = {}
        self._started = False

    def motions(self) -> Iterator[Motion] | Motions:  # pragma: no cover - abstract
        raise NotImplementedError

    def on_done(self) -> Status:
        """Called when every motion succeeded; verify and return SUCCESS or FAILURE."""
        return Status.SUCCESS

    @property
    def last_info(self) -> dict[str, Any]:
        """Deprecated: the last finished motion's info; take it from the yield instead."""
        warnings.warn("MotionSkill.last_info is deprecated: use `info = yield motion`",
                      DeprecationWarning, stacklevel=2)
        return self._info

    def initialise(self) -> None:
        self.handle = None
        self._info = {}
        self._started = False
        self._plan = self.motions()

    def update(self) -> Status:
        backend = self.require_backend()
        plan = self._plan
        if plan is None:
            return self.fail("motion skill ticked without initialise()")
        while True:
            if self.handle is None:
                try:
                    motion = self._next_motion(plan)
                except StopIteration:
                    return self.on_done()
                self.handle = backend.start(motion)
            status, feedback = self.handle.poll()
            self.feedback_message = feedback
            if status == Status.RUNNING:
                return Status.RUNNING
            if status == Status.FAILURE:
                return self.fail(feedback or f"{type(self).__name__} motion failed",
                                 code=FailureCode.MOTION_FAILED)
            self._info = dict(self.handle.info)
            self.handle = None

    def _next_motion(self, plan: Iterator[Motion]) -> Motion:
        """The plan's next motion; a generator past its first yield is sent the last info."""
        if self._started and isinstance(plan, Generator):
            motion: Motion = plan.send(self._info)  # isinstance() forgets the item type
            return motion
        self._started = True
        return next(plan)

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.handle is not None:
            self.handle.cancel()
        self.handle = None
