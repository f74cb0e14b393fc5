"""Where a clause ends in a stream of text, without parsing it: the one rule
read/1 and the top level (piped or typed) use to cut text into clauses.

A clause ends at a `.` that is a token of its own followed by layout, `%`
or the end of the input. Quoted text, `0'c` character codes, numbers such
as `1.5` and comments are skipped, so a `. ` inside any of them does not
end the clause. The scan is incremental: given more text it resumes at the
start of the token it could not finish (a block comment or quoted text
running over lines is not searched again from its start).

A quote left open at the end of a line ends its clause at that line end.
Quoted text (`'...'`, `"..."`, `` `...` ``) may not hold a raw newline:
recall's reader rejects one as `unterminated quoted text` (ISO 6.4.2; a
`\\` just before the newline continues the text, and this scan follows it).
Such a clause is a syntax error whatever comes after, so it is cut at the
line end and the reader reports it there; the next line starts a new
clause. Nothing waits for a closing quote: a stray quote in piped input
costs its own line only, and Enter on a line with an open quote submits it.
(SWI-Prolog lets quoted text span lines, so it reads to the next quote.)
"""
from __future__ import annotations

SYMBOL_CHARS = frozenset("+-*/\\^<>=~:.?@#&$")

# What the top level needs to know of the text read so far (ClauseScanner.state).
BLANK = "blank"          # only layout and comments
OPEN = "open"            # a clause has not ended yet
COMPLETE = "complete"    # the last clause has ended, and nothing but layout follows


class ClauseScanner:
    """Scans `text` from `pos`; `seen_token` says whether anything but
    layout and comments came before the scan position in this clause."""

    def __init__(self, pos: int = 0) -> None:
        self.pos = pos
        self.seen_token = False
        self.ended = False         # state(): a clause has ended in the text so far
        # Where an unfinished comment or quoted text resumes: the scan
        # stopped inside the token starting at _resume_at, at _resume_from.
        self._resume_at = -1
        self._resume_from = 0

    def scan(self, text: str, at_eof: bool) -> int | None:
        """The index just after the clause's end (its `.`, or the line end
        after a quote left open), or None when the text holds no end yet
        (more input is needed, or `at_eof` and there is none)."""
        i, n = self.pos, len(text)
        if i != self._resume_at:
            self._resume_at = -1     # a hint is good for the next scan of its own token only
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
                j = text.find("*/", self._resume(i, i + 2))
                if j < 0:
                    self._stop_inside(i, max(i + 2, n - 1))
                    return None
                i = j + 2
                continue
            self.seen_token = True
            if c in "'\"`":
                j = _quoted_end(text, self._resume(i, i + 1), c, at_eof)
                if j < 0:
                    self._stop_inside(i, -j - 1)
                    return None
                if text[j - 1] == "\n":      # open at the line end: the clause ends here
                    self.pos = j
                    return j
                i = j
                continue
            if c == "0" and nxt == "'":
                j = _char_code_end(text, i + 2)
                if j is None or (j >= n and not at_eof):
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

    def _resume(self, start: int, default: int) -> int:
        """Where to go on with the token starting at `start`: where the last
        scan stopped inside it, or `default` when it is new."""
        return self._resume_from if start == self._resume_at else default

    def _stop_inside(self, start: int, at: int) -> None:
        self._resume_at, self._resume_from = start, at

    def state(self, text: str, at_eof: bool = False) -> str:
        """What `text` holds, for the top level: BLANK, OPEN or COMPLETE
        (the last clause has ended and only layout or comments follow it;
        clauses before it may have ended too). `text` is the lines read so
        far, each with its line end; called again with more lines it
        resumes where it stopped, so each line is scanned once. `at_eof`:
        no more text will come."""
        while True:
            end = self.scan(text, at_eof)
            if end is None:
                break
            self.ended = True
            self.seen_token = False     # what follows an end belongs to the next clause
        if self.seen_token or self.pos < len(text):
            return OPEN
        return COMPLETE if self.ended else BLANK


def text_state(text: str) -> str:
    """The state of `text` ended by a line end: what the top level asks of
    the query typed so far when Enter is pressed."""
    return ClauseScanner().state(text if text.endswith("\n") else text + "\n")


def blank(text: str) -> bool:
    """Only layout and comments."""
    return text_state(text) == BLANK


def clause_complete(text: str) -> bool:
    """The text ends a clause (and holds nothing but layout after it)."""
    return text_state(text) == COMPLETE


def _quoted_end(text: str, j: int, quote: str, at_eof: bool) -> int:
    """The index after the closing `quote` (escapes and doubled quotes
    skipped) or after the raw newline that leaves the text open; when the
    text ends first, -1 - (the index to resume at)."""
    n = len(text)
    while j < n:
        d = text[j]
        if d == "\\":
            if j + 1 >= n:
                return -1 - j
            j += 2
            continue
        if d == quote:
            if j + 1 < n and text[j + 1] == quote:
                j += 2
                continue
            if j + 1 >= n and not at_eof:
                return -1 - j     # a doubled quote may follow: need more text
            return j + 1
        if d == "\n":
            return j + 1
        j += 1
    return -1 - n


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
