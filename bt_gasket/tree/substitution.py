"""Swap nodes of a built tree, chosen by path, for scripted stand-ins or nodes of your own.

BehaviorTree.CPP's substitution rules (`addSubstitutionRule`): the production tree runs
unchanged except where a rule names a node. A node's path is the names from the root down,
joined by '/' (`Binary+/run the plan/each step/press`); a pattern is a glob over it, as in
BehaviorTree.CPP: `*` matches any run of characters ('/' included, so `Binary+/*/press` finds
a press at any depth) and `?` one character. A rule replaces each node its
pattern matches (the first rule that matches wins, and nothing below a replaced node is
looked at) by a stand-in spec or by `factory(original) -> Behaviour`. Stand-ins, after
BehaviorTree.CPP's TestNode: `always_success`, `always_failure`, `running` (forever), and
`success_after:N` / `failure_after:N` (RUNNING for N ticks, then that status). A pattern
that matches nothing is an error, so a renamed node cannot turn a test into a no-op.
"""

from __future__ import annotations

import difflib
import functools
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

from bt_gasket import blackboard as bb
from bt_gasket.errors import ConfigError

__all__ = ["Rule", "StandIn", "node_paths", "parse_rule", "stand_in", "substitute"]

Factory = Callable[[Behaviour], Behaviour]
SPECS = ("always_success", "always_failure", "running", "success_after:N", "failure_after:N")


class StandIn(Behaviour):
    """RUNNING for `delay` ticks after each start, then `result` (None: RUNNING forever).

    A FAILURE is recorded on /last_failure, as a skill's would be, so the run's reason names
    the stand-in rather than an older failure.
    """

    def __init__(self, name: str, result: Status | None, delay: int = 0, spec: str = "") -> None:
        super().__init__(name=name)
        if delay < 0:
            raise ValueError(f"a stand-in's delay must be >= 0 ticks, got {delay}")
        self.result = result
        self.delay = delay
        self.spec = spec
        self.ticks = 0

    def initialise(self) -> None:
        self.ticks = 0

    def update(self) -> Status:
        self.ticks += 1
        if self.result is None or self.ticks <= self.delay:
            self.feedback_message = f"stand-in ({self.spec}): running"
            return Status.RUNNING
        self.feedback_message = f"stand-in ({self.spec})"
        if self.result == Status.FAILURE:
            py_trees.blackboard.Blackboard.set(bb.LAST_FAILURE, bb.Failure(
                skill=self.name, reason=f"stand-in ({self.spec})"))
        return self.result


def stand_in(spec: str, name: str) -> StandIn:
    """The stand-in a spec names (see the module's doc); ConfigError for an unknown spec."""
    text = spec.strip()
    fixed = {"always_success": (Status.SUCCESS, 0), "always_failure": (Status.FAILURE, 0),
             "running": (None, 0)}
    if text in fixed:
        result, delay = fixed[text]
        return StandIn(name, result, delay, text)
    kind, _, count = text.partition(":")
    if kind in ("success_after", "failure_after") and count.strip().isdigit():
        status = Status.SUCCESS if kind == "success_after" else Status.FAILURE
        return StandIn(name, status, int(count), text)
    close = difflib.get_close_matches(kind, [s.split(":")[0] for s in SPECS], n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ConfigError(f"unknown stand-in {spec!r}{hint}; allowed: {', '.join(SPECS)}")


@dataclass(frozen=True)
class Rule:
    """Replace the nodes whose path matches pattern by a stand-in spec or a factory's node."""

    pattern: str
    replacement: str | Factory

    def matches(self, path: str) -> bool:
        return _regex(self.pattern).fullmatch(path) is not None

    def build(self, original: Behaviour) -> Behaviour:
        if isinstance(self.replacement, str):
            return stand_in(self.replacement, original.name)
        node = self.replacement(original)
        if not isinstance(node, Behaviour):
            raise ConfigError(f"the factory for {self.pattern!r} returned "
                              f"{type(node).__name__}, not a py_trees Behaviour")
        return node


def parse_rule(text: str) -> Rule:
    """`PATTERN=SPEC` (the CLI's form) as a Rule; the spec is checked at once."""
    pattern, sep, spec = text.rpartition("=")
    if not sep or not pattern.strip() or not spec.strip():
        raise ConfigError(f"--substitute takes PATTERN=SPEC (e.g. '*/press=always_success'); "
                          f"got {text!r}")
    stand_in(spec, "check")  # an unknown spec fails before anything runs
    return Rule(pattern.strip(), spec.strip())


def node_paths(root: Behaviour) -> Iterator[tuple[str, Behaviour]]:
    """(path, node) of every node, parents before children."""
    stack: list[tuple[str, Behaviour]] = [(root.name, root)]
    while stack:
        path, node = stack.pop()
        yield path, node
        stack.extend((f"{path}/{c.name}", c) for c in reversed(node.children))


def substitute(root: Behaviour,
               rules: Mapping[str, str | Factory] | list[Rule]) -> Behaviour:
    """Apply the rules to the tree in place; returns the root (a new one if it was replaced).

    Raises ConfigError for a pattern that matches no node or an unknown stand-in.
    """
    ordered = list(rules) if isinstance(rules, list) else [
        Rule(pattern, replacement) for pattern, replacement in rules.items()]
    for rule in ordered:
        if isinstance(rule.replacement, str):
            stand_in(rule.replacement, "check")
    paths = [path for path, _ in node_paths(root)]
    for rule in ordered:
        if not any(rule.matches(p) for p in paths):
            raise ConfigError(_no_match(rule.pattern, paths))
    new_root = root
    stack: list[tuple[str, Behaviour]] = [(root.name, root)]
    while stack:
        path, node = stack.pop()
        match = next((r for r in ordered if r.matches(path)), None)
        if match is None:
            stack.extend((f"{path}/{c.name}", c) for c in reversed(node.children))
            continue
        replacement = match.build(node)
        if node is root:
            new_root = replacement
        else:
            _replace(node, replacement)
    return new_root


def _replace(node: Behaviour, replacement: Behaviour) -> None:
    parent = node.parent
    if isinstance(parent, py_trees.composites.Composite):
        parent.replace_child(node, replacement)
    elif isinstance(parent, py_trees.decorators.Decorator):
        parent.decorated = replacement
        parent.children = [replacement]
        replacement.parent = parent
        node.parent = None
    else:
        raise ConfigError(f"cannot replace {node.name!r}: its parent "
                          f"{type(parent).__name__} is neither a composite nor a decorator")


@functools.lru_cache(maxsize=256)
def _regex(pattern: str) -> re.Pattern[str]:
    return re.compile("".join(".*" if c == "*" else "." if c == "?" else re.escape(c)
                              for c in pattern))


def _no_match(pattern: str, paths: list[str]) -> str:
    by_name = {path.rsplit("/", 1)[-1]: path for path in reversed(paths)}
    close = difflib.get_close_matches(pattern, paths, n=1, cutoff=0.6) or [
        by_name[n] for n in difflib.get_close_matches(pattern.rsplit("/", 1)[-1], list(by_name),
                                                      n=1, cutoff=0.6)]
    hint = f" (did you mean {close[0]!r}?)" if close else f" (paths look like {paths[-1]!r})"
    return (f"substitution pattern {pattern!r} matches no node of the tree{hint}; a path is "
            "the node names from the root joined by '/', and '*' matches any characters")
