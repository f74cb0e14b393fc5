"""The one clause scanner (lang/clause_text.py) that read/1 and the top
level share: incremental scans agree with whole-text scans, and a quote left
open at a line end ends its clause there."""
from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang.clause_text import BLANK, COMPLETE, OPEN, ClauseScanner, blank, clause_complete, text_state

PIECES = st.sampled_from(["a", "X", "'q.", "'", "\"s.\"", "0'.", "0'", "/*", "*/", "% c", ".", ". ",
                          "1.5", "f(", ")", "\n", " ", "=..", "\\", "`", "''", "a\\\nb"])


def _ends(chunks: list[str]) -> list[int]:
    """The clause ends found scanning `chunks` as they arrive (read/1's way)."""
    scanner, text, ends = ClauseScanner(), "", []
    for k, chunk in enumerate(chunks):
        text += chunk
        while (end := scanner.scan(text, at_eof=k == len(chunks) - 1)) is not None:
            ends.append(end)
            scanner = ClauseScanner(end)
    return ends


@settings(max_examples=300, deadline=None)
@given(st.lists(PIECES, max_size=30), st.lists(st.integers(0, 60), max_size=6))
def test_scanning_in_chunks_finds_the_ends_a_whole_scan_finds(pieces, cuts):
    text = "".join(pieces)
    bounds = sorted({min(c, len(text)) for c in cuts} | {0, len(text)})
    chunks = [text[a:b] for a, b in zip(bounds, bounds[1:])] or [""]
    assert _ends(chunks) == _ends([text])


def test_a_quote_open_at_a_line_end_ends_the_clause_after_the_newline():
    text = "t('abc\ndef').\nu(1).\n"
    assert _ends([text]) == [7, 14, 19]        # line 1; line 2 opens a quote too; u(1).
    assert text_state("X = 'a.") == COMPLETE    # what Enter submits
    assert text_state("X = 'a\\") == OPEN      # a backslash continues it on the next line
    assert _ends(["X = 'a\\\nb'. Y.\n"]) == [11, 14]


def test_block_comments_and_blank_text():
    assert text_state("/* a\n") == OPEN and not blank("/* a")
    assert blank(" % c\n/* b */ ") and text_state("") == BLANK
    assert clause_complete("a. % c") and not clause_complete("a. b")
