"""Marked YAML values -> a py_trees tree: documents, includes, defaults, subtrees, nodes.

Every check that can fail raises TreeError at the mark of the offending key or value, so the
CLI prints one `FILE:LINE:COL: message` line and exits 2.
"""

from __future__ import annotations

import enum
import inspect
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pydantic
from py_trees.behaviour import Behaviour

from bt_gasket.skill import Skill
from bt_gasket.tree.builtins import BUILTINS, NodeType, Setting
from bt_gasket.tree.hints import allowed, describe, did_you_mean, short, unknown
from bt_gasket.tree.registry import (
    Registry,
    default_registry,
    is_dotted_path,
    load_dotted,
    skill_name_of,
)
from bt_gasket.tree.settings import check_scalar, node_name, select_children
from bt_gasket.tree.source import Mark, YList, YMap, new_map, parse_yaml, read_text
from bt_gasket.tree.subtrees import (
    Defaults,
    Marked,
    Subtree,
    check_argument,
    has_name,
    substitute,
)
from bt_gasket.tree.trust import Trust, inside

DOCUMENT_KEYS = ("version", "defaults", "include", "subtrees", "root")
SUBTREE_KEYS = ("params", "tree", "doc")
SKILL_SETTINGS = ("name", "remap")
MAX_NODES = 20_000
MAX_INCLUDE_NAME = 1024
WORD_KEY = re.compile(r"^[A-Za-z_][\w-]{0,39}$")




@dataclass
class Builder:
    """Builds trees; `registry` is filled on first need (importing skills costs a little).

    `trust` says which modules dotted paths may import and which folders (besides the tree's
    own) includes may read; `roots` are those folders, fixed when the top file is known.
    """

    registry_override: Registry | None = None
    subtrees: dict[str, Subtree] = field(default_factory=dict)
    loaded: set[Path] = field(default_factory=set)
    node_count: int = 0
    trust: Trust = field(default_factory=Trust)
    roots: tuple[Path, ...] = ()

    @property
    def registry(self) -> Registry:
        return self.registry_override or default_registry()

    # --- documents -----------------------------------------------------------------------

    def load_file(self, path: Path) -> Behaviour:
        text = read_text(path)
        self.trust = self.trust.beside(path)
        self.roots = (path.parent.resolve(), *self.trust.include_dirs)
        doc = self._document(path, text, None, ())
        return self._root(doc, str(path))

    def load_string(self, text: str, file: str, base: Path) -> Behaviour:
        self.roots = (base.resolve(), *self.trust.include_dirs)
        doc = self._parse(text, file)
        return self._root(self._read_document(doc, file, base, ()), file)

    def _root(self, doc: tuple[YMap, Defaults], file: str) -> Behaviour:
        data, defaults = doc
        if "root" not in data:
            raise data.mark.error("the tree file has no `root:` node")
        root = substitute(data["root"], data.value_mark("root"), {}, None)
        return self.node(root, data.value_mark("root"), defaults, ())

    def _parse(self, text: str, file: str) -> YMap:
        data, mark = parse_yaml(text, file)
        if not isinstance(data, YMap):
            raise mark.error(f"a tree file is a mapping with keys {', '.join(DOCUMENT_KEYS)}; "
                             f"got {describe(data)}")
        return data

    def _check_keys(self, data: YMap) -> None:
        """Unknown top-level keys; one that is not a short word is not quoted (the file may
        be no tree at all, and its first line a secret)."""
        for key in data:
            if key in DOCUMENT_KEYS:
                continue
            if isinstance(key, str) and WORD_KEY.match(key):
                raise data.key_mark(key).error(unknown("top-level key", key, DOCUMENT_KEYS))
            raise data.key_mark(key).error(
                f"this is not a tree file: a tree file is a mapping with keys "
                f"{', '.join(DOCUMENT_KEYS)} (its first key is not one; not quoted)")

    def _document(self, path: Path, text: str, at: Mark | None,
                  stack: tuple[Path, ...]) -> tuple[YMap, Defaults]:
        data = self._parse(text, str(path))
        return self._read_document(data, str(path), path.parent, (*stack, path.resolve()))

    def _read_document(self, data: YMap, file: str, base: Path,
                       stack: tuple[Path, ...]) -> tuple[YMap, Defaults]:
        self._check_keys(data)
        if "version" in data and (data["version"] != 1 or isinstance(data["version"], bool)):
            raise data.value_mark("version").error(
                f"unsupported version {data['version']!r}; allowed: 1")
        if "include" in data:
            self._includes(data["include"], data.value_mark("include"), base, stack)
        defaults = self._defaults(data.get("defaults"), data.value_mark("defaults"))
        if "subtrees" in data:
            self._subtrees(data["subtrees"], data.value_mark("subtrees"), defaults)
        return data, defaults

    def _includes(self, value: Any, mark: Mark, base: Path, stack: tuple[Path, ...]) -> None:
        items: list[Marked]
        if isinstance(value, str):
            items = [(value, mark)]
        elif isinstance(value, YList):
            items = [(v, value.item_mark(i)) for i, v in enumerate(value)]
        else:
            raise mark.error(f"include takes a file name or a list of file names; got "
                             f"{describe(value)}")
        for name, at in items:
            path = self._include_path(name, at, base)
            resolved = path.resolve()
            if resolved in stack:
                chain = " -> ".join(p.name for p in (*stack, resolved))
                raise at.error(f"include cycle: {chain}")
            if resolved in self.loaded:
                continue
            self.loaded.add(resolved)
            if not path.is_file():
                raise at.error(f"included file not found: {path}")
            self._document(path, read_text(path, at), at, stack)

    def _include_path(self, name: Any, at: Mark, base: Path) -> Path:
        """base/name, checked: a plain file name inside the tree's folder or an allowed one."""
        if not isinstance(name, str) or not name:
            raise at.error(f"include entries are file names; got {describe(name)}")
        if len(name) > MAX_INCLUDE_NAME:
            raise at.error(f"include name of {len(name)} characters; file names are at most "
                           f"{MAX_INCLUDE_NAME}")
        if any(ord(c) < 0x20 or ord(c) == 0x7F for c in name):
            raise at.error(f"include name {name!r} has a control character or NUL")
        path = base / name
        try:
            resolved = path.resolve()
            resolved.is_file()
        except (OSError, ValueError, RuntimeError) as exc:
            raise at.error(f"cannot use include {name!r}: {exc}") from None
        if not inside(resolved, self.roots):
            folder = self.roots[0] if self.roots else base
            raise at.error(f"include {name!r} is outside the tree's folder {folder}; includes "
                           "stay inside it (allow another folder with --include-dir DIR, or "
                           "`include_dirs:` in bt_gasket_trust.yaml)")
        return path

    def _defaults(self, value: Any, mark: Mark) -> Defaults:
        if value is None:
            return {}
        if not isinstance(value, YMap):
            raise mark.error(f"defaults maps a skill name to its params; got {describe(value)}")
        out: Defaults = {}
        for tag, params in value.items():
            tag_mark = value.key_mark(tag)
            cls = self._skill_class(tag, tag_mark, context="defaults for")
            if params is None:
                params = new_map(value.value_mark(tag))
            if not isinstance(params, YMap):
                raise value.value_mark(tag).error(
                    f"defaults for {tag} must be a mapping of params; got {describe(params)}")
            for key in params:
                _check_param_name(cls, tag, key, params.key_mark(key))
            out[str(tag)] = {k: (v, params.value_mark(k)) for k, v in params.items()}
        return out

    def _subtrees(self, value: Any, mark: Mark, defaults: Defaults) -> None:
        if not isinstance(value, YMap):
            raise mark.error(f"subtrees maps a name to a subtree; got {describe(value)}")
        for name, body in value.items():
            at = value.key_mark(name)
            if not isinstance(name, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
                raise at.error(f"subtree names are words of letters, digits and _; got {name!r}")
            if name in BUILTINS:
                raise at.error(f"subtree name {name!r} is a built-in node type; choose another")
            if name in self.registry.skills:
                raise at.error(f"subtree name {name!r} is a registered skill; choose another")
            if name in self.subtrees:
                raise at.error(f"subtree {name!r} is defined twice (first at "
                               f"{self.subtrees[name].mark})")
            body_mark = value.value_mark(name)
            if isinstance(body, YMap) and "tree" in body:
                for key in body:
                    if key not in SUBTREE_KEYS:
                        raise body.key_mark(key).error(unknown("subtree key", key, SUBTREE_KEYS))
                params = body.get("params")
                if params is None:
                    params = new_map(body_mark)
                if not isinstance(params, YMap):
                    raise body.value_mark("params").error(
                        f"subtree params map a name to its default value; got {describe(params)}")
                for key in params:
                    if not isinstance(key, str) or not re.match(r"^[A-Za-z_]\w*$", key):
                        raise params.key_mark(key).error(
                            f"subtree parameter names are words; got {key!r}")
                    if key == "name":
                        raise params.key_mark(key).error(
                            "`name` is the display name of every node; call the parameter "
                            "something else")
                doc = body.get("doc", "")
                if not isinstance(doc, str):
                    raise body.value_mark("doc").error("doc must be a string")
                sub = Subtree(name, params, body["tree"], body.value_mark("tree"), at,
                              defaults, doc)
            elif isinstance(body, YMap) and "params" in body:
                raise body.mark.error(f"subtree {name!r} has params but no `tree:`")
            else:
                sub = Subtree(name, new_map(body_mark), body, body_mark, at, defaults)
            self.subtrees[name] = sub

    # --- nodes -----------------------------------------------------------------------------

    def node(self, value: Any, mark: Mark, defaults: Defaults, stack: tuple[str, ...]) -> Behaviour:
        """Build one node (and its children) from its marked YAML value."""
        self.node_count += 1
        if self.node_count > MAX_NODES:
            raise mark.error(f"the tree expands to more than {MAX_NODES} nodes")
        if isinstance(value, str):
            tag, settings, tag_mark = value, new_map(mark), mark
        elif isinstance(value, YMap):
            if len(value) != 1:
                keys = ", ".join(str(k) for k in value) or "none"
                raise value.mark.error(
                    f"a node is a mapping with exactly one key, its type; got keys: {keys} "
                    "(indent a node's settings under its type)")
            tag, settings = next(iter(value.items()))
            tag_mark = value.key_mark(tag)
            if settings is None:
                settings = new_map(value.value_mark(tag))
            if not isinstance(settings, YMap):
                raise value.value_mark(tag).error(
                    f"the settings of {tag!r} must be a mapping such as {{name: x}}; got "
                    f"{describe(settings)}")
        else:
            raise mark.error(f"expected a node such as `sequence: {{children: [...]}}`; got "
                             f"{describe(value)}")
        if not isinstance(tag, str):
            raise tag_mark.error(f"a node type is a word; got {describe(tag)}")
        name = node_name(settings, tag)
        if tag in BUILTINS:
            return self._builtin(BUILTINS[tag], name, settings, tag_mark, defaults, stack)
        if tag in self.subtrees:
            return self._use_subtree(self.subtrees[tag], settings, tag_mark, defaults, stack)
        if is_dotted_path(tag):
            try:
                obj = load_dotted(tag, self.trust)
            except ValueError as exc:
                raise tag_mark.error(str(exc)) from None
            if not (inspect.isclass(obj) and issubclass(obj, Behaviour)):
                # checked before anything is called: only a Behaviour class is a node type
                raise tag_mark.error(f"{tag} is not a py_trees Behaviour subclass; only "
                                     "Behaviour classes can be node types")
            if issubclass(obj, Skill):
                name = node_name(settings, skill_name_of(obj))
                return self._skill(obj, tag, name, settings, tag_mark, defaults)
            return self._behaviour(obj, tag, name, settings, tag_mark)
        if tag in self.registry.skills:
            return self._skill(self.registry.skills[tag], tag, name, settings, tag_mark, defaults)
        raise tag_mark.error(self._unknown_type(tag))

    def _unknown_type(self, tag: str) -> str:
        names = [*BUILTINS, *self.subtrees, *self.registry.skills]
        message = unknown("node type", tag, names)
        if self.registry.errors:
            message += f" [note: {self.registry.errors[0]}]"
        return message

    def _skill_class(self, tag: Any, mark: Mark, context: str) -> type[Skill]:
        if not isinstance(tag, str):
            raise mark.error(f"{context} a skill needs a skill name; got {describe(tag)}")
        if is_dotted_path(tag):
            try:
                obj = load_dotted(tag, self.trust)
            except ValueError as exc:
                raise mark.error(str(exc)) from None
            if inspect.isclass(obj) and issubclass(obj, Skill):
                return obj
            raise mark.error(f"{context} {tag}: not a Skill subclass, so it has no params model")
        if tag in self.registry.skills:
            return self.registry.skills[tag]
        message = unknown("skill", tag, self.registry.skills)
        if tag in BUILTINS or tag in self.subtrees:
            message = f"{context} {tag!r}: defaults apply to skills only"
        raise mark.error(message)

    def _builtin(self, spec: NodeType, name: str, settings: YMap, tag_mark: Mark,
                 defaults: Defaults, stack: tuple[str, ...]) -> Behaviour:
        for key in settings:
            if key != "name" and key not in spec.settings:
                raise settings.key_mark(key).error(
                    unknown(f"setting of {spec.name}", key, ["name", *spec.settings]))
        values: dict[str, Any] = {}
        for key, setting in spec.settings.items():
            if key not in settings:
                if setting.required:
                    raise tag_mark.error(f"{spec.name} needs `{key}:` ({setting.doc})")
                values[key] = setting.default
                continue
            values[key] = self._setting(spec.name, key, setting, settings[key],
                                        settings.value_mark(key), defaults, stack)
        if spec.name == "parallel":
            values["selected"] = select_children(values, settings, tag_mark)
        try:
            return spec.build(name, values)
        except (TypeError, ValueError) as exc:
            raise tag_mark.error(f"{spec.name}: {exc}") from None

    def _setting(self, owner: str, key: str, setting: Setting, value: Any, mark: Mark,
                 defaults: Defaults, stack: tuple[str, ...]) -> Any:
        where = f"{owner}.{key}"
        kind = setting.kind
        if kind == "node":
            if isinstance(value, YList):
                raise mark.error(f"{where} takes one node, not a list (use `children:` on a "
                                 "composite for several)")
            return self.node(value, mark, defaults, stack)
        if kind == "nodes":
            if not isinstance(value, YList):
                raise mark.error(f"{where} takes a list of nodes; got {describe(value)}")
            count = len(value)
            if count < setting.min_items or (setting.max_items and count > setting.max_items):
                want = (f"exactly {setting.min_items}" if setting.max_items == setting.min_items
                        else f"at least {setting.min_items}")
                raise mark.error(f"{owner} takes {want} child node(s); got {count}")
            return [self.node(v, value.item_mark(i), defaults, stack) for i, v in enumerate(value)]
        return check_scalar(owner, key, setting, value, mark)

    def _skill(self, cls: type[Skill], tag: str, name: str, settings: YMap, tag_mark: Mark,
               defaults: Defaults) -> Behaviour:
        params: dict[str, Marked] = dict(defaults.get(tag, {}))
        for key, value in settings.items():
            if key in SKILL_SETTINGS:
                continue
            _check_param_name(cls, tag, key, settings.key_mark(key))
            params[key] = (value, settings.value_mark(key))
        try:
            model = cls.Params(**{k: v for k, (v, _) in params.items()})
        except pydantic.ValidationError as exc:
            err = exc.errors()[0]
            loc = [str(p) for p in err.get("loc", ())]
            at = params[loc[0]][1] if loc and loc[0] in params else settings.mark
            field_name = ".".join(loc) or "params"
            got = f" (got {short(err['input'])})" if loc and loc[0] in params else ""
            raise at.error(f"{tag}: {field_name}: {err['msg']}{got}") from None
        except Exception as exc:  # a params validator may raise more than ValueError
            raise settings.mark.error(f"{tag}: invalid params: {type(exc).__name__}: {exc}") \
                from None
        remap = self._remap(cls, tag, settings)
        try:
            return cls(name=name, params=model, remap=remap)
        except Exception as exc:
            raise tag_mark.error(f"cannot build {tag}: {type(exc).__name__}: {exc}") from None

    def _remap(self, cls: type[Skill], tag: str, settings: YMap) -> dict[str, str]:
        value = settings.get("remap")
        if value is None:
            return {}
        mark = settings.value_mark("remap")
        if not isinstance(value, YMap):
            raise mark.error(f"{tag}.remap maps a blackboard key to another key; got "
                             f"{describe(value)}")
        from bt_gasket import blackboard as bb

        keys = [*cls.READS, *cls.WRITES, bb.LAST_FAILURE]
        out = {}
        for key, target in value.items():
            if key not in keys:
                raise value.key_mark(key).error(unknown(f"blackboard key of {tag}", key, keys))
            if not isinstance(target, str) or not target.startswith("/") or len(target) < 2:
                raise value.value_mark(key).error(
                    f"{tag}.remap: {key} must map to a key such as /channel_before; got "
                    f"{target!r}")
            out[key] = target
        return out

    def _behaviour(self, obj: type[Behaviour], tag: str, name: str | None, settings: YMap,
                   tag_mark: Mark) -> Behaviour:
        kwargs = {k: _as_enum(obj, k, v, settings.value_mark(k)) for k, v in settings.items()}
        kwargs.setdefault("name", name if name != tag else getattr(obj, "__name__", tag))
        try:
            signature = inspect.signature(obj)
        except (TypeError, ValueError):
            signature = None
        if signature is not None:
            accepts_any = any(p.kind == p.VAR_KEYWORD for p in signature.parameters.values())
            if "name" not in signature.parameters and not accepts_any:
                kwargs.pop("name")
            try:
                signature.bind(**kwargs)
            except TypeError as exc:
                params = [p for p in signature.parameters if p != "self"]
                raise settings.mark.error(f"{tag}: {exc}; its parameters: "
                                          f"{allowed(params) or 'none'}") from None
        try:
            node = obj(**kwargs)
        except Exception as exc:
            raise tag_mark.error(f"cannot build {tag}: {type(exc).__name__}: {exc}") from None
        if not isinstance(node, Behaviour):
            raise tag_mark.error(f"{tag} returned {type(node).__name__}, not a py_trees "
                                 "Behaviour")
        if "name" in settings:
            node.name = str(settings["name"])
        return node

    def _use_subtree(self, sub: Subtree, settings: YMap, tag_mark: Mark, defaults: Defaults,
                     stack: tuple[str, ...]) -> Behaviour:
        if sub.name in stack:
            raise tag_mark.error(f"subtree cycle: {' -> '.join((*stack, sub.name))}")
        args: dict[str, Marked] = {k: (v, sub.params.value_mark(k)) for k, v in sub.params.items()}
        for key, value in settings.items():
            if key == "name":
                continue
            if key not in sub.params:
                names = list(sub.params)
                hint = (f"; parameters of {sub.name}: {', '.join(names)}" if names
                        else f"; {sub.name} takes no parameters")
                raise settings.key_mark(key).error(
                    f"unknown parameter {key!r} of subtree {sub.name}"
                    f"{did_you_mean(str(key), names)}{hint}")
            check_argument(sub, key, value, settings.value_mark(key))
            args[key] = (value, settings.value_mark(key))
        body = substitute(sub.tree, sub.tree_mark, args, sub.name)
        merged: Defaults = {tag: dict(params) for tag, params in sub.defaults.items()}
        for tag, params in defaults.items():
            merged.setdefault(tag, {}).update(params)
        node = self.node(body, sub.tree_mark, merged, (*stack, sub.name))
        if "name" in settings:
            node.name = node_name(settings, sub.name)
        elif not has_name(body):
            node.name = sub.name
        return node


# --- helpers -------------------------------------------------------------------------------


def _check_param_name(cls: type[Skill], tag: str, key: Any, mark: Mark) -> None:
    fields = cls.Params.model_fields
    names = set(fields) | {f.alias for f in fields.values() if f.alias}
    if key in names:
        return
    if cls.Params.model_config.get("extra") == "allow":
        return
    hint = f"; params of {tag}: {allowed(sorted(fields))}" if fields else f"; {tag} takes no params"
    raise mark.error(f"unknown param {key!r} of {tag}{did_you_mean(str(key), names)}{hint}"
                     f" (node settings: {', '.join(SKILL_SETTINGS)})")


def _as_enum(obj: Any, key: str, value: Any, mark: Mark) -> Any:
    """A plain behaviour's enum argument (py_trees Status, policies) given by member name."""
    target = getattr(obj, "__init__", obj) if inspect.isclass(obj) else obj
    try:
        hint = typing.get_type_hints(target).get(key)
    except Exception:  # unresolvable annotations: pass the value as written
        return value
    options = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union,
                                                                   types.UnionType) else (hint,)
    for option in options:
        if typing.get_origin(option) is list and isinstance(value, list):
            inner = typing.get_args(option)
            if inner and _is_enum(inner[0]):
                return [_member(inner[0], key, v, mark) for v in value]
        elif _is_enum(option) and isinstance(value, str):
            return _member(option, key, value, mark)
    return value


def _is_enum(hint: Any) -> bool:
    return inspect.isclass(hint) and issubclass(hint, enum.Enum)


def _member(enum_type: type[enum.Enum], key: str, value: Any, mark: Mark) -> Any:
    if not isinstance(value, str):
        return value
    members = {m.name.lower(): m for m in enum_type}
    if value.lower() not in members:
        names = [m.name for m in enum_type]
        raise mark.error(f"{key}: {unknown(enum_type.__name__, value, names)}")
    return members[value.lower()]
