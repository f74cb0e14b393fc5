"""Reading queries: when is the input complete, what can be completed, and
the colours (Pygments' Prolog lexer).

A query is complete when its last token is an end token: a `.` followed by
white space, a `%` comment or the end of the text, outside quotes, comments
and `0'c` character codes (SWI's rule). What follows it is then parsed by
the lang reader, whose syntax errors are reported, not waited on.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

from prompt_toolkit.completion import Completer, Completion
from prompt_toolkit.document import Document

_SYMBOL = set("+-*/\\^<>=~:.?@#&$")
_ALNUM = re.compile(r"[A-Za-z0-9_]")


def clause_complete(text: str) -> bool:
    """True when `text` ends with a terminating `.` (see the module doc)."""
    i, n = 0, len(text)
    last_end = False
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
                return False           # inside a block comment
            i = j + 2
            continue
        last_end = False
        if c in "'\"`":
            j = i + 1
            while True:
                if j >= n:
                    return False       # inside quoted text
                d = text[j]
                if d == "\\":
                    j += 2
                    continue
                if d == c:
                    if j + 1 < n and text[j + 1] == c:
                        j += 2
                        continue
                    break
                j += 1
            i = j + 1
            continue
        if c.isdigit():
            if c == "0" and i + 1 < n and text[i + 1] == "'":
                j = i + 2
                if j >= n:
                    return False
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
    return last_end


def blank(text: str) -> bool:
    """Only white space and comments."""
    stripped = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    stripped = re.sub(r"%[^\n]*", " ", stripped)
    return not stripped.strip()


# ---------------------------------------------------------------------------
# Completion

_WORD = re.compile(r"[a-z][A-Za-z0-9_]*\Z")


def _in_quotes_or_comment(text: str) -> bool:
    """Whether the end of `text` is inside quotes or a comment (no completion there)."""
    quote = None
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if quote:
            if c == "\\":
                i += 2
                continue
            if c == quote:
                quote = None
        elif c in "'\"`":
            if c == "'" and i > 0 and text[i - 1] == "0" and (i < 2 or not text[i - 2].isalnum()):
                i += 2
                continue
            quote = c
        elif c == "%":
            j = text.find("\n", i)
            if j < 0:
                return True
            i = j
        elif c == "/" and i + 1 < n and text[i + 1] == "*":
            j = text.find("*/", i + 2)
            if j < 0:
                return True
            i = j + 1
        i += 1
    return quote is not None


class RecallCompleter(Completer):
    """Predicate names (`name/arity` as meta), frame names and slot names."""

    def __init__(self, engine: Any) -> None:
        self.engine = engine

    def candidates(self) -> dict[str, str]:
        """name -> what it is ("member/2", "frame", "slot"); hidden `$` names are left out."""
        e = self.engine
        found: dict[str, set[str]] = {}
        for name, arity in list(e.table) + list(e.preds):
            if name.startswith("$") or not _WORD.match(name):
                continue
            found.setdefault(name, set()).add(f"{name}/{arity}")
        for kind, names in (("frame", _frame_names(e)), ("slot", _slot_names(e))):
            for name in names:
                if _WORD.match(name):
                    found.setdefault(name, set()).add(kind)
        return {name: ", ".join(sorted(kinds)) for name, kinds in found.items()}

    def get_completions(self, document: Document, complete_event: Any) -> Iterable[Completion]:
        before = document.text_before_cursor
        m = re.search(r"[A-Za-z0-9_]*\Z", before)
        word = m.group(0) if m else ""
        if not word or not word[0].islower():
            return
        if _in_quotes_or_comment(before[: len(before) - len(word)]):
            return
        for name, meta in sorted(self.candidates().items()):
            if name.startswith(word) and name != word:
                yield Completion(name, start_position=-len(word), display_meta=meta)


def _frame_store(e: Any) -> Any:
    try:
        from recall.lang.frames import frame_store
    except ImportError:
        return None
    try:
        return frame_store(e)
    except Exception:
        return None


def _frame_names(e: Any) -> list[str]:
    store = _frame_store(e)
    try:
        return list(store.names()) if store is not None else []
    except Exception:
        return []


def _slot_names(e: Any) -> list[str]:
    store = _frame_store(e)
    try:
        return list(store.slot_names()) if store is not None else []
    except Exception:
        return []


def prolog_lexer() -> Any:
    """prompt-toolkit lexer for queries, or None when Pygments is missing."""
    try:
        from prompt_toolkit.lexers import PygmentsLexer
        from pygments.lexers import PrologLexer
    except ImportError:
        return None
    return PygmentsLexer(PrologLexer)
