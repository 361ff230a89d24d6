"""Text from files, made safe to print on a terminal.

A dataset's ``created_by`` or agent names, or a checkpoint's fields, come from whoever wrote the
file; printed as they are, control characters in them (an escape sequence, a carriage return, a
right-to-left override) could rewrite what a terminal shows. :func:`printable` escapes them.

>>> printable("made by \\x1b[2Jmcgd\\r")
'made by \\\\x1b[2Jmcgd\\\\r'
"""

from __future__ import annotations

import unicodedata

UNPRINTABLE_CATEGORIES = frozenset({"Cc", "Cf"})
"""Unicode's control and format characters (C0, DEL, C1, bidirectional overrides, zero-width)."""


def printable(text: str, keep_newlines: bool = False) -> str:
    """``text`` with every control or format character written as its Python escape
    (``\\x1b``, ``\\u202e``); newlines are kept if ``keep_newlines``."""
    return "".join(
        character
        if unicodedata.category(character) not in UNPRINTABLE_CATEGORIES
        or (keep_newlines and character == "\n")
        else character.encode("unicode_escape").decode("ascii")
        for character in text
    )
