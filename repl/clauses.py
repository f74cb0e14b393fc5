"""When is a query complete: the rule the top level uses to know that the
text typed (or piped) so far ends a clause, and whether text is blank.

A query is complete when its last token is an end token: a `.` followed by
white space, a `%` comment or the end of the text, outside quotes, comments
and `0'c` character codes (SWI's rule). What follows it is then parsed by
the lang reader, whose syntax errors are reported, not waited on.

The scan can resume where it stopped (`ClauseScanner.feed`), so piped input
is scanned once, line by line, however long a clause runs.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

_SYMBOL = set("+-*/\\^<>=~:.?@#&$")
_ALNUM = re.compile(r"[A-Za-z0-9_]")


@dataclass(frozen=True)
class ScanState:
    """Where a scan stopped: in code (with whether the last token was an
    end), inside quoted text (which quote), or inside a block comment."""
    mode: str = "code"          # "code", "quote", "comment"
    quote: str = ""
    last_end: bool = False


START = ScanState()


def _close_quote(text: str, i: int, q: str) -> int:
    """Index just past the quote closing at or after `i`, or -1 when the text ends inside."""
    n = len(text)
    j = i
    while j < n:
        d = text[j]
        if d == "\\":
            j += 2
            continue
        if d == q:
            if j + 1 < n and text[j + 1] == q:
                j += 2
                continue
            return j + 1
        j += 1
    return -1


def scan(text: str, state: ScanState = START) -> ScanState:
    """The state after `text`, starting from `state`."""
    i, n = 0, len(text)
    last_end = state.last_end
    if state.mode == "quote":
        i = _close_quote(text, 0, state.quote)
        if i < 0:
            return state
        last_end = False
    elif state.mode == "comment":
        j = text.find("*/")
        if j < 0:
            return state
        i = j + 2
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
            continue
        if c == "%":
            j = text.find("\n", i)
            i = n if j < 0 else j + 1
            continue
        if c == "/" and i + 1 < n and text[i + 1] == "*":
            j = text.find("*/", i + 2)
            if j < 0:
                return ScanState("comment", "", last_end)
            i = j + 2
            continue
        last_end = False
        if c in "'\"`":
            j = _close_quote(text, i + 1, c)
            if j < 0:
                return ScanState("quote", c, False)
            i = j
            continue
        if c.isdigit():
            if c == "0" and i + 1 < n and text[i + 1] == "'":
                j = i + 2
                if j >= n:
                    return ScanState("code", "", False)
                if text[j] == "\\":
                    j += 2
                elif text[j] == "'" and j + 1 < n and text[j + 1] == "'":
                    j += 2
                else:
                    j += 1
                i = j
                continue
            j = i
            while j < n and (text[j].isalnum() or text[j] == "_"):
                j += 1
            if j + 1 < n and text[j] == "." and text[j + 1].isdigit():
                j += 1
                while j < n and (text[j].isalnum() or text[j] in "_"):
                    j += 1
                if j < n and text[j] in "+-" and text[j - 1] in "eE":
                    j += 1
                    while j < n and text[j].isdigit():
                        j += 1
            i = j
            continue
        if _ALNUM.match(c):
            j = i
            while j < n and _ALNUM.match(text[j]):
                j += 1
            i = j
            continue
        if c in _SYMBOL:
            j = i
            while j < n and text[j] in _SYMBOL:
                j += 1
            if j == i + 1 and c == "." and (j == n or text[j].isspace() or text[j] == "%"):
                last_end = True
            i = j
            continue
        i += 1                          # punctuation: ( ) [ ] { } , | ! ;
    return ScanState("code", "", last_end)


def clause_complete(text: str) -> bool:
    """True when `text` ends with a terminating `.` (see the module doc)."""
    end = scan(text)
    return end.mode == "code" and end.last_end


class ClauseScanner:
    """Lines in, complete clauses out: `feed(line)` says whether the lines
    fed since the last clause now end one."""

    def __init__(self) -> None:
        self.state = START

    def feed(self, line: str) -> bool:
        self.state = scan(line, self.state)
        done = self.state.mode == "code" and self.state.last_end
        if done:
            self.state = START
        return done

    def reset(self) -> None:
        self.state = START


def blank(text: str) -> bool:
    """Only white space and comments."""
    stripped = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    stripped = re.sub(r"%[^\n]*", " ", stripped)
    return not stripped.strip()
