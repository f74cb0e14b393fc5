"""Completion and colours for the interactive prompt (prompt-toolkit, and
Pygments' Prolog lexer): predicate, frame and slot names."""
from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

from prompt_toolkit.completion import Completer, Completion
from prompt_toolkit.document import Document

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
    from recall.lang.frames import frame_store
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
