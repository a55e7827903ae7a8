"""Backends: the MuJoCo twin (default) and the UR5 over ur-rtde.

Build one from a config: `make_backend(MujocoConfig(channel="curved", seed=3))` or
`make_backend(UR5Config(robot="robot.yaml", dry_run=True))` (configs.py, factory.py).

Each backend package has an `options` module (argparse only, cheap) with
`add_arguments(group)`, `config_from_args(args)` and `create(args) -> Backend`, so
`bt-gasket run` can offer every backend's flags without importing MuJoCo or ur_rtde up front.
An options module may also define `borrows(args) -> tuple[str, ...]`, the other backends
whose flags it uses too (the UR5 dry run in the twin reads the twin's). A flag of a backend
that is not in use is refused, so a promised output (a stream, a video) is never silently
dropped.
"""

from __future__ import annotations

import argparse
import importlib

from bt_gasket.backends.base import Backend
from bt_gasket.backends.configs import BackendConfig, MujocoConfig, UR5Config
from bt_gasket.backends.factory import make_backend
from bt_gasket.errors import ConfigError

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "Backend", "BackendConfig", "MujocoConfig",
           "UR5Config", "add_backend_arguments", "config_from_args", "create_backend",
           "make_backend"]

BACKENDS = ("mujoco", "ur5")
DEFAULT_BACKEND = "mujoco"


def add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND,
                        help="where the tree acts (default: the MuJoCo twin)")
    flags: dict[str, list[tuple[str, str, object]]] = {}
    for name in BACKENDS:
        options = importlib.import_module(f"bt_gasket.backends.{name}.options")
        group = parser.add_argument_group(f"{name} backend")
        options.add_arguments(group)
        flags[name] = [(a.dest, a.option_strings[0], a.default) for a in group._group_actions]
    parser.set_defaults(backend_flags=flags)


def create_backend(args: argparse.Namespace) -> Backend:
    """The backend the flags describe: config_from_args, then make_backend."""
    return make_backend(config_from_args(args))


def config_from_args(args: argparse.Namespace) -> BackendConfig:
    """The backend's config from the flags; a flag of an unused backend is a ConfigError.

    The UR5's dry run in the twin (--twin) gets the twin's config from the twin's flags here,
    above both packages, so the robot's options never import the twin's.
    """
    options = importlib.import_module(f"bt_gasket.backends.{args.backend}.options")
    _refuse_unused_flags(args, options)
    config: BackendConfig  # what every backend's options.config_from_args returns
    if args.backend == "ur5":
        twin = None
        if getattr(args, "ur5_twin", False):
            from bt_gasket.backends.mujoco.options import config_from_args as twin_config

            twin = twin_config(args)
        config = options.config_from_args(args, twin=twin)
    else:
        config = options.config_from_args(args)
    return config


def _refuse_unused_flags(args: argparse.Namespace, options: object) -> None:
    borrows = getattr(options, "borrows", None)
    in_use = {args.backend, *(borrows(args) if borrows is not None else ())}
    for name, flags in getattr(args, "backend_flags", {}).items():
        if name in in_use:
            continue
        for dest, flag, default in flags:
            if getattr(args, dest, default) != default:
                raise ConfigError(f"{flag} belongs to the {name} backend, which this run does "
                                  f"not use (--backend {args.backend}); drop it or add "
                                  f"--backend {name}")
