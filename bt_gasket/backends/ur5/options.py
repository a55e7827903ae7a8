"""Command-line options of the ur5 backend: flags -> UR5Config (argparse only; cheap)."""

from __future__ import annotations

import argparse

from bt_gasket.backends.base import Backend
from bt_gasket.backends.configs import MujocoConfig, UR5Config
from bt_gasket.errors import ConfigError


def add_arguments(group: argparse._ArgumentGroup) -> None:
    """Add this backend's flags to `bt-gasket run` (and trials)."""
    group.add_argument("--robot", dest="ur5_robot", metavar="ROBOT.yaml", default=None,
                       help="the cell's robot config (see examples/robot.yaml)")
    group.add_argument("--dry-run", dest="ur5_dry_run", action="store_true",
                       help="connect to nothing: log the command stream a real run would send")
    group.add_argument("--images", dest="ur5_images", metavar="DIR", default=None,
                       help="overhead images from a folder instead of the camera (name order; "
                            "uses DIR/camera.yaml when present)")
    group.add_argument("--twin", dest="ur5_twin", action="store_true",
                       help="with --dry-run: the MuJoCo twin (--channel, --seed) supplies the "
                            "images and the physics, so verifying trees run to their end")
    group.add_argument("--stream", dest="ur5_stream", metavar="FILE.jsonl", default=None,
                       help="write every motion and ur_rtde command here ('-': stdout; "
                            "a dry run prints to stdout by default)")


def borrows(args: argparse.Namespace) -> tuple[str, ...]:
    """A dry run in the twin (--twin) uses the twin's flags (--channel, --seed, ...) too."""
    return ("mujoco",) if getattr(args, "ur5_twin", False) else ()


def config_from_args(args: argparse.Namespace, twin: MujocoConfig | None = None) -> UR5Config:
    """The UR5Config the flags describe. With --twin the caller passes the twin's config (built
    from the twin's flags above both packages); --twin without it is refused."""
    if getattr(args, "ur5_twin", False) and twin is None:
        raise ConfigError("--twin needs the twin's settings: build the backend with "
                          "bt_gasket.backends.create_backend")
    return UR5Config(
        robot=getattr(args, "ur5_robot", None),
        dry_run=bool(getattr(args, "ur5_dry_run", False)),
        images=getattr(args, "ur5_images", None),
        stream=getattr(args, "ur5_stream", None),
        twin=twin,
    )


def create(args: argparse.Namespace) -> Backend:
    """Build the UR5 backend from the flags and connect it (robot, gripper, camera)."""
    from bt_gasket.backends import config_from_args as backend_config
    from bt_gasket.backends.factory import make_backend

    return make_backend(backend_config(args))
