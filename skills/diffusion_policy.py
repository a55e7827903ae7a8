"""DiffusionPolicy: a learned policy as a skill, under receding-horizon control.

Every 1/rate s of backend time the skill samples an observation (the same the demonstrations
hold: bt_gasket.learning.observation); when the previous chunk is done it infers from the
last n_obs_steps of them and servos the next n_action_steps actions (one target per control
period, through the backend's Servo motion and its safety envelope), as Chi et al. (2023) run
their policy. It ends SUCCESS once `idle_chunks` chunks in a row moved the tool less than
`idle_motion` (the policy has finished and holds still) or at `max_time`, and lets the tree
judge the result; a refused or failed servo is its FAILURE. Inference time per call is kept
(`inference_ms`, wall; `inference_cpu_ms`, this thread's CPU, the figure that does not
grow with the machine's load) and shown in the feedback.

Every `look_every` s it perceives the scene from the overhead frame (the channel once, then
the gasket): the low-dimensional policy's keypoints come from that look, as the
demonstrator's came from its last perception, and it measures progress, the share of the
channel the perceived gasket lies in (check_assembled's measure). With `stall_time` set, no
gain of `stall_gain` in that share for `stall_time` s opens the jaws and fails the skill with
code policy_stalled, so a tree can fall back to a procedural plan from what is seated
(trees/diffusion_policy_fallback.yaml).
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

import numpy as np
from py_trees.common import Status
from pydantic import BaseModel, ConfigDict, Field

from bt_gasket.backends.base import Servo
from bt_gasket.blackboard import FailureCode
from bt_gasket.errors import SafetyLimitError
from bt_gasket.skill import Skill


class DiffusionPolicy(Skill):
    """Run a learned policy: infer an action chunk, servo through it, repeat."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        policy: str = Field("policy", description="a trained policy folder or policy.pt "
                            "(bt-gasket train-policy), or stub:NAME for a registered stub")
        n_action_steps: int | None = Field(None, ge=1, description="actions executed per "
                                           "inference (default: the policy's, 8)")
        rate: float = Field(10.0, gt=0, le=50, description="control rate, Hz (the data's)")
        speed: float = Field(0.25, gt=0, description="m/s cap on the servo's tool speed "
                             "(the demonstrator's MoveTo speed: a lower cap lags the policy "
                             "behind its own plan)")
        max_time: float = Field(540.0, gt=0, description="s of backend time before it stops")
        idle_chunks: int = Field(3, ge=1, description="chunks without motion that end it")
        idle_motion: float = Field(0.002, ge=0, description="m a chunk must move the tool")
        image_size: int = Field(96, ge=16, le=640, description="px, as the policy was trained")
        look_every: float = Field(1.0, gt=0, description="s between perceptions of the scene "
                                  "(the low-dimensional policy's keypoints, the progress)")
        stall_time: float | None = Field(None, gt=0, description="s without progress in "
                                         "insertion that fail the skill (policy_stalled); "
                                         "unset: never")
        stall_gain: float = Field(0.05, gt=0, le=1, description="share of the channel the "
                                  "gasket must gain to count as progress")
        tolerance: float = Field(0.006, gt=0, description="m: gasket centreline to channel "
                                 "for a channel point to count as filled")

    params: Params

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.policy: Any = None
        self.inference_ms: list[float] = []
        self.inference_cpu_ms: list[float] = []
        self._history: deque[dict[str, np.ndarray]] = deque()
        self._handle: Any = None
        self._next_obs = 0.0
        self._started = 0.0
        self._idle = 0
        self._chunk_start: np.ndarray | None = None
        self._next_look = 0.0
        self._channel: Any = None
        self._gasket: Any = None
        self.share: float | None = None  # the last perceived share of the channel filled
        self._best = -1.0
        self._progress_at = 0.0
        self._stalled: str | None = None

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        if self.policy is None:
            from bt_gasket.learning.policies import load_policy

            self.policy = load_policy(self.params.policy)

    def initialise(self) -> None:
        self._history = deque(maxlen=int(self.policy.n_obs_steps))
        self._handle = None
        self._next_obs = self._started = self.now()
        self._idle = 0
        self._chunk_start = None
        self._next_look = self._started
        self._channel = self._gasket = self.share = self._stalled = None
        self._best = -1.0
        self._progress_at = self._started

    def _observe(self, now: float) -> dict[str, np.ndarray]:
        from bt_gasket.learning import observation as obs

        backend = self.require_backend()
        looking = now + 1e-9 >= self._next_look
        wants_image = getattr(self.policy, "obs", "image") != "lowdim"
        # a render costs about 13 ms of CPU: the low-dimensional policy renders at look_every
        frame = backend.capture("overhead") if looking or wants_image else None
        if looking:
            self._look(frame, now)
            self._next_look += self.params.look_every
        sample = {"state": obs.proprio(backend),
                  "env": obs.environment_state(self._channel, self._gasket)}
        if wants_image:
            assert frame is not None
            sample["image"] = obs.resize(frame.image, self.params.image_size)
        return sample

    def _look(self, frame: Any, now: float) -> None:
        """Perceive channel (once) and gasket; a look that fails keeps the last estimates."""
        from bt_gasket.perception import perceive_scene

        result = perceive_scene(frame, what="both" if self._channel is None else "gasket",
                                channel=self._channel)
        if result.channel is not None:
            self._channel = result.channel.estimate
        if result.gasket is not None:
            self._gasket = result.gasket.estimate
            if self._channel is not None:
                self.share = _filled(self._channel, self._gasket, self.params.tolerance)
                if self.share >= self._best + self.params.stall_gain:
                    self._best, self._progress_at = self.share, now

    def update(self) -> Status:
        backend = self.require_backend()
        now = self.now()
        if now + 1e-9 >= self._next_obs:
            self._history.append(self._observe(now))
            self._next_obs += 1.0 / self.params.rate
        if self._stalled is not None:
            return self._release_and_fail()
        stall = self.params.stall_time
        if stall is not None and now - self._progress_at >= stall:
            seen = f"{self._best:.0%} of the channel filled" if self._best >= 0 else \
                "no gasket in the channel perceived"
            self._stalled = f"policy stalled: no progress in insertion for {stall:g} s ({seen})"
            if self._handle is not None:
                self._handle.cancel()
            from bt_gasket.backends.base import Release

            self._handle = backend.start(Release())
            return Status.RUNNING
        if self._handle is not None:
            status, feedback = self._handle.poll()
            if status == Status.RUNNING:
                return Status.RUNNING
            self._handle = None
            if status == Status.FAILURE:
                return self.fail(f"policy servo failed: {feedback}", FailureCode.MOTION_FAILED)
            if self._chunk_done(backend):
                return Status.SUCCESS
        if now - self._started >= self.params.max_time:
            self.feedback_message = f"stopped at max_time {self.params.max_time:g} s"
            return Status.SUCCESS
        return self._infer_and_servo(backend)

    def _chunk_done(self, backend: Any) -> bool:
        """Whether the policy has held still for idle_chunks chunks."""
        here = backend.tcp_pose().position
        moved = float(np.linalg.norm(here - self._chunk_start)) if self._chunk_start is not None \
            else np.inf
        self._idle = self._idle + 1 if moved < self.params.idle_motion else 0
        if self._idle >= self.params.idle_chunks:
            self.feedback_message = f"policy idle for {self._idle} chunks: done"
            return True
        return False

    def _infer_and_servo(self, backend: Any) -> Status:
        history = list(self._history)
        history = history[:1] * (int(self.policy.n_obs_steps) - len(history)) + history
        t0, c0 = time.perf_counter(), time.thread_time()
        actions = np.asarray(self.policy.predict(history))
        ms = (time.perf_counter() - t0) * 1000.0
        cpu = (time.thread_time() - c0) * 1000.0
        self.inference_ms.append(ms)
        self.inference_cpu_ms.append(cpu)
        first = int(self.policy.n_obs_steps) - 1
        n = self.params.n_action_steps or int(self.policy.n_action_steps)
        chunk = actions[first:first + n]
        from bt_gasket.learning.observation import action_pose

        targets = [action_pose(a) for a in chunk]
        motion = Servo(tuple(p for p, _ in targets), period=1.0 / self.params.rate,
                       speed=self.params.speed,
                       jaws=tuple(float(np.clip(j, 0.0, backend.tool.jaw_stroke))
                                  for _, j in targets))
        try:
            self._handle = backend.start(motion)
        except SafetyLimitError as exc:
            return self.fail(f"the policy commanded an unsafe target: {exc}",
                             FailureCode.MOTION_FAILED)
        self._chunk_start = backend.tcp_pose().position
        # where the tool is, its jaws and the perceived progress: what a trial's tick log
        # needs to tell whether the policy picks, places in the mouth and presses
        share = f"{self.share:.0%}" if self.share is not None else "?"
        state = history[-1]["state"]
        self.feedback_message = (f"inference {len(self.inference_ms)}: {ms:.0f} ms "
                                 f"({cpu:.0f} ms CPU), "
                                 f"{len(chunk)} actions; tool z {state[2] * 1000:.0f} mm, "
                                 f"jaws {state[4] * 1000:.0f} mm, {share} filled")
        return Status.RUNNING

    def _release_and_fail(self) -> Status:
        """The jaws open (the fallback starts with the rope free), then the stall is failed."""
        assert self._stalled is not None
        status, _ = self._handle.poll() if self._handle is not None else (Status.SUCCESS, "")
        if status == Status.RUNNING:
            return Status.RUNNING
        self._handle = None
        return self.fail(self._stalled, FailureCode.POLICY_STALLED)

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self._handle is not None:
            self._handle.cancel()
        self._handle = None


def _filled(channel: Any, gasket: Any, tolerance: float, spacing: float = 0.005) -> float:
    """The share of the channel's points within tolerance of the gasket's centreline."""
    from bt_gasket.planning import ChannelPath, gasket_path

    path, rope = ChannelPath.of(channel), gasket_path(gasket)
    n = max(int(path.length / spacing), 2)
    us = np.linspace(0.0, 1.0, n, endpoint=not path.closed)
    return float(np.mean([rope.distance(path.point(float(u))) <= tolerance for u in us]))
