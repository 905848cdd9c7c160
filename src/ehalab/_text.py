"""Text for a terminal: names from files (a scenario's or circuit's name and
description, keys, values in messages) printed so that they cannot drive the
terminal. Control characters (C0 but newline and tab, DEL, C1: ``ESC [ 2 J``
clears a screen, ``ESC ] 52`` writes the clipboard) and the bidirectional
overrides (which reorder what is shown) are written as ``\\xNN`` / ``\\uNNNN``.
"""

from __future__ import annotations

import re

__all__ = ["printable"]

_UNSAFE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e"
                     "\u2066-\u2069]")


def printable(text: object) -> str:
    """``str(text)`` with every character that could control a terminal escaped.

    Parameters
    ----------
    text : object
        What is printed (converted with ``str``).

    Returns
    -------
    str
        The same text, newlines and tabs kept, control characters as
        ``\\xNN`` and direction overrides as ``\\uNNNN``.
    """
    return _UNSAFE.sub(lambda m: f"\\x{ord(m[0]):02x}" if ord(m[0]) < 256
                       else f"\\u{ord(m[0]):04x}", str(text))
