"""Untrusted text (node names, feedback, file names) made safe to print on a terminal.

A tree file chooses its node names, and a skill its feedback; an escape sequence in either
would reach the terminal as a command (clear the screen, move the cursor, draw a fake
status). Every such string is drawn through `printable`, which writes each control character
as a visible escape (`\\x1b`), so the text reads as what it is and cannot steer the terminal.
"""

from __future__ import annotations

import re

# C0 and C1 controls, DEL, and the Unicode bidirectional overrides and isolates (which
# reorder what follows them on the line, the "Trojan Source" trick).
_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def _escape(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: object) -> str:
    """str(text) with every control character written as an escape, on one line."""
    return _UNSAFE.sub(_escape, str(text))
