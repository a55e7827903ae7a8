"""YAML text -> plain values that remember where they were written (file, line, column).

PyYAML's compose API keeps a mark on every node; we turn the node graph into dict and list
subclasses carrying those marks, so every later error can name FILE:LINE:COL. Duplicate keys,
which PyYAML silently accepts, are errors here.

A tree file is untrusted input: only regular files are read (a FIFO or a device would block or
never end), and the number of values after alias expansion is capped while converting, since
each level of nested aliases multiplies the work ("billion laughs": ten levels of ten aliases
are 10^10 values from a few hundred bytes).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from bt_gasket.errors import TreeError
from bt_gasket.printable import printable
from bt_gasket.tree.hints import short

MAX_DEPTH = 200
MAX_VALUES = 100_000  # values after alias expansion: 5 a node over MAX_NODES; shipped: < 400
MAX_BYTES = 4 * 1024 * 1024
MERGE_TAG = "tag:yaml.org,2002:merge"


@dataclass(frozen=True)
class Mark:
    """A place in a tree file, 1-based."""

    file: str
    line: int
    col: int

    def error(self, message: str) -> TreeError:
        """A TreeError here: one line, control characters escaped, whatever it quotes."""
        return TreeError(printable(" ".join(message.splitlines())), printable(self.file),
                         self.line, self.col)

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


class YMap(dict):
    """A YAML mapping: `mark` of the mapping, `key_marks` and `value_marks` per key."""

    mark: Mark
    key_marks: dict[Any, Mark]
    value_marks: dict[Any, Mark]

    def key_mark(self, key: Any) -> Mark:
        return self.key_marks.get(key, self.mark)

    def value_mark(self, key: Any) -> Mark:
        return self.value_marks.get(key, self.key_mark(key))


class YList(list):
    """A YAML sequence: `mark` of the sequence and `marks` of each item."""

    mark: Mark
    marks: list[Mark]

    def item_mark(self, index: int) -> Mark:
        return self.marks[index] if index < len(self.marks) else self.mark


def new_map(mark: Mark) -> YMap:
    m = YMap()
    m.mark, m.key_marks, m.value_marks = mark, {}, {}
    return m


def new_list(mark: Mark) -> YList:
    lst = YList()
    lst.mark, lst.marks = mark, []
    return lst


def read_text(path: Path, mark: Mark | None = None) -> str:
    """The text of a regular file, or a TreeError at mark (or at the file itself)."""
    where = mark or Mark(str(path), 1, 1)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; we refuse it just after
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise where.error(f"no such tree file: {path}") from None
    except IsADirectoryError:
        raise where.error(f"{path} is a directory, not a tree file") from None
    except OSError as exc:
        raise where.error(f"cannot read {path}: {exc.strerror}") from None
    except ValueError:  # a NUL in the name
        raise where.error(f"{path!r} is not a valid file name") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise where.error(f"{path} is a directory, not a tree file")
        if not stat.S_ISREG(info.st_mode):
            raise where.error(f"{path} is not a regular file (a pipe or a device?); tree "
                              "files are plain files")
        if info.st_size > MAX_BYTES:
            raise where.error(f"{path} is {info.st_size} bytes; tree files are at most "
                              f"{MAX_BYTES} bytes")
        with os.fdopen(os.dup(fd), "rb") as file:
            data = file.read(MAX_BYTES + 1)
    except OSError as exc:
        raise where.error(f"cannot read {path}: {exc.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > MAX_BYTES:
        raise where.error(f"{path} is over {MAX_BYTES} bytes; tree files are smaller")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise where.error(f"{path} is not UTF-8 text ({exc.reason})") from None


def parse_yaml(text: str, file: str) -> tuple[Any, Mark]:
    """Parse one YAML document into marked values; (value, mark of the document)."""
    loader: _Loader | None = None
    try:
        loader = _Loader(text, file)  # its reader rejects NUL and control characters here
        node = loader.get_single_node()
        if node is None:
            raise Mark(file, 1, 1).error("the file is empty; a tree file needs at least `root:`")
        return _Converter(loader, file).convert(node, 0), _mark(node.start_mark, file)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        context = f" ({exc.context})" if exc.context and exc.problem else ""
        where = _clamp(_mark(mark, file), text) if mark is not None else Mark(file, 1, 1)
        raise where.error(f"invalid YAML: {problem}{context}") from None
    except yaml.reader.ReaderError as exc:
        line, col = _line_col(text, exc.position)
        char = exc.character if isinstance(exc.character, int) else ord(exc.character[:1] or "?")
        raise Mark(file, line, col).error(
            f"invalid YAML: {exc.reason}: U+{char:04X} (control characters and NUL cannot "
            "appear in a tree file)") from None
    except yaml.YAMLError as exc:
        raise Mark(file, 1, 1).error(f"invalid YAML: {exc}".splitlines()[0]) from None
    except RecursionError:
        raise Mark(file, 1, 1).error("invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def _clamp(mark: Mark, text: str) -> Mark:
    """YAML marks the end of the stream one line past the last; name the last line instead."""
    lines = text.splitlines() or [""]
    if mark.line <= len(lines):
        return mark
    return Mark(mark.file, len(lines), len(lines[-1]) + 1)


def _line_col(text: str, position: int) -> tuple[int, int]:
    before = text[:position]
    return before.count("\n") + 1, position - (before.rfind("\n") + 1) + 1


def _mark(mark: Any, file: str) -> Mark:
    return Mark(file, mark.line + 1, mark.column + 1)


class _Loader(yaml.SafeLoader):
    """SafeLoader that remembers where each alias was used and caps merge-key expansion."""

    def __init__(self, text: str, file: str) -> None:
        self.file = file
        self.alias_marks: dict[tuple[int, Any], Any] = {}
        self.merged = 0
        super().__init__(text)

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = None
        if self.check_event(yaml.AliasEvent):
            # types-PyYAML leaves Parser.peek_event unannotated (it returns the next Event)
            event = self.peek_event()  # type: ignore[no-untyped-call]
        node = super().compose_node(parent, index)
        if event is not None:
            self.alias_marks[_slot(parent, index)] = event.start_mark
        return node

    def flatten_mapping(self, node: Any) -> None:
        merging = any(key.tag == MERGE_TAG for key, _ in node.value)
        super().flatten_mapping(node)
        if merging:  # `<<: [*a, *a]` copies a's pairs: the other way aliases multiply
            self.merged += len(node.value)
            if self.merged > MAX_VALUES:
                raise _mark(node.start_mark, self.file).error(_too_many())


def _slot(parent: Any, index: Any) -> tuple[int, Any]:
    """Where a child sits: (its parent, its index or its key node)."""
    return id(parent), index if isinstance(index, int) or index is None else id(index)


def _too_many() -> str:
    return (f"the YAML expands to more than {MAX_VALUES} values (aliases `*name` repeat what "
            "they refer to, nested aliases multiply); write the tree out or use subtrees")


class _Converter:
    def __init__(self, loader: _Loader, file: str) -> None:
        self.loader = loader
        self.file = file
        self.active: set[int] = set()
        self.count = 0
        self.aliases: list[Mark] = []  # the alias uses being expanded, outermost first

    def child(self, parent: yaml.Node, index: Any, node: yaml.Node, depth: int) -> Any:
        """Convert one child, noting whether it was written as an alias."""
        used = self.loader.alias_marks.get(_slot(parent, index))
        if used is None:
            return self.convert(node, depth)
        self.aliases.append(_mark(used, self.file))
        try:
            return self.convert(node, depth)
        finally:
            self.aliases.pop()

    def scalar(self, node: yaml.ScalarNode, mark: Mark) -> Any:
        try:
            return self.loader.construct_object(node)
        except yaml.MarkedYAMLError:
            raise
        except (ValueError, OverflowError, TypeError, ArithmeticError) as exc:
            # e.g. an integer of more than 4300 digits, a timestamp such as 2024-02-30
            reason = str(exc).split(";")[0]
            raise mark.error(f"cannot read the value {short(node.value)}: {reason}") from None

    def convert(self, node: yaml.Node, depth: int) -> Any:
        mark = _mark(node.start_mark, self.file)
        self.count += 1
        if self.count > MAX_VALUES:
            raise (self.aliases[0] if self.aliases else mark).error(_too_many())
        if depth > MAX_DEPTH:
            raise mark.error(f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, mark)
        if id(node) in self.active:
            raise mark.error("a YAML alias refers to a node that contains it (recursive alias)")
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                out = new_list(mark)
                for index, item in enumerate(node.value):
                    out.append(self.child(node, index, item, depth + 1))
                    out.marks.append(_mark(item.start_mark, self.file))
                return out
            assert isinstance(node, yaml.MappingNode)
            self.loader.flatten_mapping(node)
            result = new_map(mark)
            for key_node, value_node in node.value:
                key_mark = _mark(key_node.start_mark, self.file)
                if not isinstance(key_node, yaml.ScalarNode):
                    raise key_mark.error("a mapping key must be a plain word, not a list or a "
                                         "mapping")
                key = self.scalar(key_node, key_mark)
                if key is None:
                    raise key_mark.error("empty mapping key")
                if key in result:
                    first = result.key_marks[key]
                    raise key_mark.error(f"duplicate key {key!r} (first given at line "
                                         f"{first.line})")
                result[key] = self.child(node, key_node, value_node, depth + 1)
                result.key_marks[key] = key_mark
                result.value_marks[key] = _mark(value_node.start_mark, self.file)
            return result
        finally:
            self.active.discard(id(node))
