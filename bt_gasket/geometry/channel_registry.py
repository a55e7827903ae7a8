"""The channel registry: the built-in three and the user's channel files, by name.

Every place that lists or looks up channel kinds (the twin, perception's templates, the CLI's
`--channel`, trials, benches, the blackboard's estimate) reads this registry, so a channel
file is a new channel with no code edit. A file given as `--channel FILE` is registered under
its `name:` and appended to the `BT_GASKET_CHANNELS` environment variable (files or folders,
separated by os.pathsep), which worker processes of a trial batch read on their first look-up.
"""

from __future__ import annotations

import os
from pathlib import Path

from bt_gasket.geometry.channels import BUILTINS, ChannelDef

__all__ = [
    "ENV",
    "definitions",
    "get",
    "is_channel_file",
    "names",
    "register",
    "register_file",
    "resolve",
    "unregister",
    "version",
]

ENV = "BT_GASKET_CHANNELS"
FILE_SUFFIXES = (".yaml", ".yml", ".svg")

_builtin: dict[str, ChannelDef] = {}
_user: dict[str, ChannelDef] = {}
_env_read: str | None = None
_version = 0


def version() -> int:
    """Bumped on every registration, so caches of templates know when to rebuild."""
    _read_env()
    return _version


def is_channel_file(spec: str) -> bool:
    """Whether a --channel value names a file rather than a registered name."""
    return spec.lower().endswith(FILE_SUFFIXES) or os.sep in spec or "/" in spec


def names() -> tuple[str, ...]:
    """The registered channel names: the built-ins first, then the user's in order."""
    _read_env()
    return (*BUILTINS, *_user)


def definitions() -> tuple[ChannelDef, ...]:
    """Every registered definition, in the order of names()."""
    return tuple(get(name) for name in names())


def get(spec: str) -> ChannelDef:
    """The definition of a registered name, or of a channel file (registered on the way)."""
    if spec in BUILTINS:
        if spec not in _builtin:
            _builtin[spec] = BUILTINS[spec]()
        return _builtin[spec]
    _read_env()
    if spec in _user:
        return _user[spec]
    if is_channel_file(spec):
        return register_file(spec)
    raise ValueError(f"unknown channel {spec!r}; expected one of {list(names())} or a channel "
                     "file (.yaml or .svg)")


def resolve(spec: str) -> str:
    """The registered name of a --channel value (a name, or a file it registers)."""
    return get(spec).kind


def register(definition: ChannelDef) -> ChannelDef:
    """Add a definition under its kind; a built-in name, or a name taken by another file, is
    a ValueError."""
    global _version
    name = definition.kind
    if name in BUILTINS:
        raise ValueError(f"channel name {name!r} is a built-in channel's; choose another name")
    old = _user.get(name)
    if old is not None and old.source != definition.source:
        raise ValueError(f"channel name {name!r} is already registered from "
                         f"{old.source or 'code'}; give {definition.source or 'this one'} "
                         "another name")
    _user[name] = definition
    _version += 1
    return definition


def unregister(name: str) -> None:
    """Forget a user channel (a bench's generated shapes when it is done)."""
    global _version
    if _user.pop(name, None) is not None:
        _version += 1


def register_file(path: str | Path, export: bool = True) -> ChannelDef:
    """Read, validate and register a channel file; `export` adds it to BT_GASKET_CHANNELS so
    child processes find it too. A bad file raises ChannelFileError (FILE:LINE: message)."""
    from bt_gasket.geometry.channel_files import load_channel

    file = Path(path).resolve()
    for known in _user.values():
        if known.source == str(file):
            return known
    definition = register(load_channel(file))
    if export:
        parts = [p for p in os.environ.get(ENV, "").split(os.pathsep) if p]
        if str(file) not in parts:
            os.environ[ENV] = os.pathsep.join([*parts, str(file)])
    return definition


def _read_env() -> None:
    """Register the files (and the files of folders) listed in BT_GASKET_CHANNELS once."""
    global _env_read
    value = os.environ.get(ENV, "")
    if value == _env_read:
        return
    _env_read = value
    for item in (p for p in value.split(os.pathsep) if p):
        path = Path(item)
        files = sorted(f for f in path.iterdir() if f.suffix.lower() in FILE_SUFFIXES) \
            if path.is_dir() else [path]
        for f in files:
            register_file(f, export=False)


def _reset() -> None:
    """Forget the user's channels (tests)."""
    global _env_read, _version
    _user.clear()
    _env_read = os.environ.get(ENV, "")
    _version += 1
