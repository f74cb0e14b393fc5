"""Token text to values: escapes in quoted text, number literals, and what a
double-quoted string is under the double_quotes flag. One place for both
readers (lang/reader.py's Lark path and lang/fact_reader.py's fast path), so
the two cannot disagree on a value."""
from __future__ import annotations

import re
from typing import Any

from .integers import decimal_int
from .terms import Atom, PString, mklist

_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "a": "\a", "b": "\b", "f": "\f", "v": "\v",
            "0": "\0", "\\": "\\", "'": "'", '"': '"', "`": "`", "e": "\x1b", "s": " ",
            "z": ""}


def unescape(body: str, quote: str) -> str:
    out: list[str] = []
    i, n = 0, len(body)
    while i < n:
        c = body[i]
        if c == quote and i + 1 < n and body[i + 1] == quote:
            out.append(quote)
            i += 2
            continue
        if c != "\\":
            out.append(c)
            i += 1
            continue
        i += 1
        if i >= n:
            raise ValueError("unfinished escape")
        c = body[i]
        if c == "\n":
            i += 1
        elif c == "x":
            m = re.match(r"[0-9a-fA-F]+\\?", body[i + 1:])
            if not m:
                raise ValueError("bad \\x escape")
            out.append(chr(int(m.group(0).rstrip("\\"), 16)))
            i += 1 + len(m.group(0))
        elif c.isdigit():
            m = re.match(r"[0-7]+\\?", body[i:])
            if not m:
                raise ValueError("bad octal escape")
            out.append(chr(int(m.group(0).rstrip("\\"), 8)))
            i += len(m.group(0))
        elif c in _ESCAPES:
            out.append(_ESCAPES[c])
            i += 1
        else:
            raise ValueError(f"undefined escape sequence \\{c}")
    return "".join(out)


def int_value(text: str) -> int:
    if text.startswith("0'"):
        body = text[2:]
        if body == "''":
            return ord("'")
        return ord(unescape(body, "'")) if body.startswith("\\") else ord(body)
    if text.startswith(("0x", "0o", "0b")):
        return int(text[2:], {"x": 16, "o": 8, "b": 2}[text[1]])
    return decimal_int(text.replace("_", ""))


def float_value(text: str) -> float:
    if text.endswith("Inf"):
        return float("inf")
    if text.endswith("NaN"):
        return float("nan")
    return float(text)


def string_term(text: str, mode: str) -> Any:
    """The term a double-quoted text reads as under double_quotes=`mode`."""
    if mode == "codes":
        return mklist([ord(c) for c in text])
    if mode == "chars":
        return mklist([Atom(c) for c in text])
    if mode == "atom":
        return Atom(text)
    return PString(text)
