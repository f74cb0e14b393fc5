"""Where a clause ends in a stream of text, without parsing it.

A clause ends at a `.` that is a token of its own followed by layout, `%`
or the end of the input. Quoted text, `0'c` character codes, numbers such
as `1.5` and comments are skipped, so a `. ` inside any of them does not
end the clause. The scan is incremental: given more text it resumes at the
start of the token it could not finish."""
from __future__ import annotations

SYMBOL_CHARS = frozenset("+-*/\\^<>=~:.?@#&$")


class ClauseScanner:
    """Scans `text` from `pos`; `seen_token` says whether anything but
    layout and comments came before the scan position."""

    def __init__(self, pos: int = 0) -> None:
        self.pos = pos
        self.seen_token = False
        self.unterminated = False     # the input ended inside quotes or a comment

    def scan(self, text: str, at_eof: bool) -> int | None:
        """The index just after the clause's end `.`, or None when the text
        holds no end yet (more input is needed, or `at_eof` and there is none)."""
        i, n = self.pos, len(text)
        while True:
            self.pos = i
            if i >= n:
                return None
            c = text[i]
            if c.isspace():
                i += 1
                continue
            if c == "%":
                j = text.find("\n", i)
                if j < 0:
                    if at_eof:
                        self.pos = n
                    return None
                i = j + 1
                continue
            nxt = text[i + 1] if i + 1 < n else None
            if c == "/" and nxt is None and not at_eof:
                return None
            if c == "/" and nxt == "*":
                j = text.find("*/", i + 2)
                if j < 0:
                    self.unterminated = at_eof
                    return None
                i = j + 2
                continue
            self.seen_token = True
            if c in "'\"`":
                j = _quoted_end(text, i + 1, c, at_eof)
                if j is None:
                    self.unterminated = at_eof
                    return None
                i = j
                continue
            if c == "0" and nxt == "'":
                j = _char_code_end(text, i + 2)
                if j is None or (j >= n and not at_eof):
                    if at_eof:
                        self.unterminated = True
                    return None
                i = j
                continue
            if c.isalnum() or c == "_":
                j = i + 1
                while j < n and (text[j].isalnum() or text[j] == "_"):
                    j += 1
                if c.isdigit() and j + 1 < n and text[j] == "." and text[j + 1].isdigit():
                    j += 1
                    while j < n and (text[j].isalnum() or text[j] == "_"):
                        j += 1
                    if j < n and text[j] in "+-" and text[j - 1] in "eE":
                        j += 1
                        while j < n and text[j].isdigit():
                            j += 1
                if j >= n and not at_eof:
                    return None
                i = j
                continue
            if c in SYMBOL_CHARS:
                j = i + 1
                while j < n and text[j] in SYMBOL_CHARS:
                    j += 1
                if j >= n and not at_eof:
                    return None
                if j == i + 1 and c == "." and (j >= n or text[j].isspace() or text[j] == "%"):
                    self.pos = j
                    return j
                i = j
                continue
            i += 1


def _quoted_end(text: str, j: int, quote: str, at_eof: bool) -> int | None:
    """The index after the closing `quote` (escapes and doubled quotes skipped)."""
    n = len(text)
    while j < n:
        d = text[j]
        if d == "\\":
            j += 2
            continue
        if d == quote:
            if j + 1 < n and text[j + 1] == quote:
                j += 2
                continue
            if j + 1 >= n and not at_eof:
                return None     # a doubled quote may follow: need more text
            return j + 1
        if d == "\n" and quote != "`":
            return j     # an unclosed quote ends at the line: the reader reports it
        j += 1
    return None


def _char_code_end(text: str, j: int) -> int | None:
    """The index after the character of `0'c` (`0'\\n`, `0'''`, `0''`)."""
    n = len(text)
    if j >= n:
        return None
    if text[j] == "\\":
        return j + 2 if j + 1 < n else None
    if text[j] == "'" and j + 1 < n and text[j + 1] == "'":
        return j + 2
    return j + 1
