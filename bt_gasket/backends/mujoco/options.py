"""Command-line options of the mujoco backend: flags -> MujocoConfig (argparse only; cheap)."""

from __future__ import annotations

import argparse

from bt_gasket.backends.base import Backend
from bt_gasket.backends.configs import MujocoConfig
from bt_gasket.errors import ConfigError
from bt_gasket.geometry.channel_registry import is_channel_file
from bt_gasket.geometry.channel_registry import names as channel_names


def add_arguments(group: argparse._ArgumentGroup) -> None:
    """Add this backend's flags to `bt-gasket run` (and trials)."""
    group.add_argument("--channel", default="straight", metavar="NAME|FILE",
                       help=f"the channel the twin builds: {', '.join(channel_names())} or a "
                       "channel file, .yaml or .svg (default: straight; `bt-gasket channels` "
                       "lists them)")
    group.add_argument("--seed", type=int, default=0,
                       help="scene seed: channel pose and gasket drop (default: 0)")
    group.add_argument("--viewer", action="store_true",
                       help="open MuJoCo's passive viewer (needs a display)")
    group.add_argument("--record", metavar="FILE", default=None,
                       help="write a video of the run to FILE.mp4 or FILE.gif")
    group.add_argument("--grasp", choices=("friction", "attach"), default="friction",
                       help="friction: jaws hold the rope by contact (default); attach: an "
                            "idealised weld to the nearest vertex")
    group.add_argument("--twin-param", action="append", default=[], metavar="KEY=VALUE",
                       help="override a physical parameter, e.g. rope.young=1e5 (repeatable; "
                            "see docs/twin.md)")
    group.add_argument("--twin-params", metavar="FILE", default=None,
                       help="a twin-parameter file, e.g. the rope.yaml of `bt-gasket "
                            "calibrate-rope`; --twin-param wins over it")
    group.add_argument("--arm", choices=("none", "ur5", "ur5e"), default="ur5",
                       help="the UR arm carrying the twin's gripper: drawn in every render, "
                       "and every motion's path checked for reach, joint limits, singularity "
                       "and collision and timed at the UR's joint speeds (default: ur5; none: "
                       "the floating hand, for speed comparisons; see docs/twin.md)")
    group.add_argument("--no-freeze", action="store_true",
                       help="step physics even when nothing can touch the rope (slower)")


def parse_overrides(items: list[str]) -> dict[str, float]:
    """KEY=VALUE strings -> {key: float}, with a one-line error for a malformed item."""
    out: dict[str, float] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--twin-param {item!r}: expected KEY=VALUE, e.g. rope.young=1e5")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--twin-param {item!r}: {value!r} is not a number") from None
    return out


def merged_overrides(args: argparse.Namespace) -> dict[str, float]:
    """--twin-params FILE's settings, then each --twin-param over them (the flag wins)."""
    from bt_gasket.backends.mujoco.param_files import load_twin_params

    file = getattr(args, "twin_params", None)
    base = load_twin_params(file) if file else {}
    return {**base, **parse_overrides(list(getattr(args, "twin_param", []) or []))}


def config_from_args(args: argparse.Namespace) -> MujocoConfig:
    """The MujocoConfig the flags describe (a bad --twin-param is a one-line ConfigError)."""
    overrides = merged_overrides(args)
    channel = getattr(args, "channel", "straight")
    if channel not in channel_names() and not is_channel_file(channel):
        raise ConfigError(f"--channel {channel!r}: unknown channel; expected one of "
                          f"{', '.join(channel_names())} or a channel file (.yaml or .svg)")
    return MujocoConfig(
        channel=channel,
        seed=getattr(args, "seed", 0),
        channel_pose=_fixed_pose() if getattr(args, "pose", "random") == "fixed" else None,
        overrides=overrides,
        grasp=getattr(args, "grasp", "friction"),
        freeze=not getattr(args, "no_freeze", False),
        record=getattr(args, "record", None),
        viewer=getattr(args, "viewer", False),
        arm=getattr(args, "arm", "none") or "none",
    )


def _fixed_pose() -> tuple[float, float, float]:
    """The paper's protocol: one channel pose, centred in the reachable area, yaw 0."""
    from bt_gasket.geometry.workspace import REACHABLE

    cx, cy = REACHABLE.centre
    return (float(cx), float(cy), 0.0)


def create(args: argparse.Namespace) -> Backend:
    from bt_gasket.backends.factory import make_backend

    return make_backend(config_from_args(args))


def __getattr__(name: str) -> object:
    if name == "CHANNELS":  # the channel registry lists them now (user files included)
        import warnings

        warnings.warn("bt_gasket.backends.mujoco.options.CHANNELS is deprecated; use "
                      "bt_gasket.geometry.channel_registry.names()", DeprecationWarning,
                      stacklevel=2)
        return channel_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
