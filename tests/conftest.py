"""Shared fixtures: the fake backend, alone or handed out by `bt-gasket run`."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import pytest

from bt_gasket.backends.fake import FakeBackend


def make_fake() -> FakeBackend:
    """A FakeBackend with instant motions and a summary item for the run command to print."""
    return FakeBackend(summary={"alignment": 0.5})


@dataclass
class CliBackends:
    """What `bt-gasket run` creates instead of a real backend: `make()`'s, kept in `made`."""

    make: Callable[[], FakeBackend] = make_fake
    made: list[FakeBackend] = field(default_factory=list)

    def create(self, args: object) -> FakeBackend:
        self.made.append(self.make())
        return self.made[-1]


@pytest.fixture
def fake() -> FakeBackend:
    return make_fake()


@pytest.fixture
def cli_backends(monkeypatch: pytest.MonkeyPatch) -> CliBackends:
    """`bt-gasket run` with the backend factory handing out FakeBackends (set `make`)."""
    import bt_gasket.backends

    backends = CliBackends()
    monkeypatch.setattr(bt_gasket.backends, "create_backend", backends.create)
    return backends


@pytest.fixture(autouse=True)
def _channel_registry_is_per_test() -> Iterator[None]:
    """A channel file one test registers (process-wide, and exported to BT_GASKET_CHANNELS for
    child processes) must not show up in the next test's list of channels; what a wider
    fixture registered stays. It takes no monkeypatch: set up before the test's own, it is torn
    down after it, so a test's monkeypatch.setenv cannot put back a value the registry
    exported during the test."""
    import os

    from bt_gasket.geometry import channel_registry as registry

    before = dict(registry._user)
    env = os.environ.get(registry.ENV)
    yield
    if env is None:
        os.environ.pop(registry.ENV, None)
    else:
        os.environ[registry.ENV] = env
    if dict(registry._user) != before:
        registry._reset()
        for definition in before.values():
            registry.register(definition)
