"""Where skill names come from: bt_gasket.skills, the `bt_gasket.skills` entry points, dotted paths.

A dotted path imports its module only when the load's Trust allows it (tree/trust.py).

A skill's tag in tree files is its `skill_name`, or the snake_case of its class name. Modules
that fail to import are remembered (not hidden), so an unknown-node error can say why a skill
is missing and `bt-gasket skills` can report the failure.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import inspect
import pkgutil
import re
from dataclasses import dataclass, field
from functools import cache
from types import ModuleType
from typing import Any

from bt_gasket.skill import MotionSkill, Skill
from bt_gasket.tree.trust import ENTRY_POINT_GROUP, MODULE_NAME, Trust

SKILLS_PACKAGE = "bt_gasket.skills"
_ABSTRACT = (Skill, MotionSkill)


def snake_case(name: str) -> str:
    """PickPlace -> pick_place, CheckSeated -> check_seated, HTTPPing -> http_ping."""
    name = re.sub(r"([A-Z]+)([A-Z][a-z])", r"\1_\2", name)
    return re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name).lower()


def skill_name_of(cls: type) -> str:
    declared = getattr(cls, "skill_name", None)
    return declared if declared else snake_case(cls.__name__)


@dataclass
class Registry:
    """Skill classes by tag, where each came from, and the import failures met on the way."""

    skills: dict[str, type[Skill]] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)

    def add(self, cls: type[Skill], origin: str) -> None:
        name = skill_name_of(cls)
        known = self.skills.get(name)
        if known is cls:
            return
        if known is not None:
            self.errors.append(f"skill name {name!r} is used twice: by {self.origins[name]} "
                               f"and by {origin}; set skill_name on one of them")
            return
        self.skills[name] = cls
        self.origins[name] = origin

    def add_module(self, module: ModuleType) -> None:
        for cls in skills_in_module(module):
            self.add(cls, f"{cls.__module__}:{cls.__qualname__}")


def skills_in_module(module: ModuleType) -> list[type[Skill]]:
    """The concrete Skill subclasses defined (not merely imported) in module."""
    found = []
    for _, obj in inspect.getmembers(module, inspect.isclass):
        if (issubclass(obj, Skill) and obj not in _ABSTRACT and obj.__module__ == module.__name__
                and not inspect.isabstract(obj) and not obj.__dict__.get("abstract", False)):
            found.append(obj)
    return found


@cache
def default_registry() -> Registry:
    """The registry of this process: built once, on first use."""
    return build_registry()


def build_registry() -> Registry:
    """Scan bt_gasket.skills and the entry points now (default_registry caches this)."""
    registry = Registry()
    try:
        package = importlib.import_module(SKILLS_PACKAGE)
    except Exception as exc:
        registry.errors.append(f"cannot import {SKILLS_PACKAGE}: {type(exc).__name__}: {exc}")
        package = None
    if package is not None:
        registry.add_module(package)
        for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
            if info.name.startswith("_"):
                continue
            module_name = f"{SKILLS_PACKAGE}.{info.name}"
            try:
                registry.add_module(importlib.import_module(module_name))
            except Exception as exc:
                registry.errors.append(f"cannot import {module_name}: "
                                       f"{type(exc).__name__}: {exc}")
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            loaded = ep.load()
        except Exception as exc:
            registry.errors.append(f"cannot load entry point {ep.name} = {ep.value}: "
                                   f"{type(exc).__name__}: {exc}")
            continue
        if isinstance(loaded, ModuleType):
            registry.add_module(loaded)
        elif inspect.isclass(loaded) and issubclass(loaded, Skill):
            registry.add(loaded, f"entry point {ep.name} = {ep.value}")
        else:
            registry.errors.append(f"entry point {ep.name} = {ep.value} is neither a module "
                                   "nor a Skill subclass")
    return registry


def is_dotted_path(tag: str) -> bool:
    return ":" in tag


def load_dotted(path: str, trust: Trust) -> Any:
    """`pkg.mod:Name` -> the object; ValueError with a one-line reason when it cannot.

    The module is imported only when `trust` allows it: importing runs its top level.
    """
    module_name, _, attr = path.partition(":")
    if not MODULE_NAME.match(module_name) or not MODULE_NAME.match(attr):
        raise ValueError(f"dotted path {path!r} must look like package.module:ClassName")
    if not trust.allows(module_name):
        raise ValueError(trust.refusal(module_name))
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ValueError(f"cannot import module {module_name!r}: {exc}") from None
    except Exception as exc:
        raise ValueError(f"importing {module_name!r} raised {type(exc).__name__}: {exc}") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            from bt_gasket.tree.hints import did_you_mean

            names = [n for n in dir(obj) if not n.startswith("_")]
            raise ValueError(f"{module_name} has no attribute {part!r}"
                             f"{did_you_mean(part, names)}")
        obj = getattr(obj, part)
    return obj
