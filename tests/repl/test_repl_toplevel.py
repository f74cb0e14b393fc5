"""The interactive top level, driven through prompt-toolkit's pipe input."""
from __future__ import annotations

import _thread
import threading

import pytest

from recall.lang import Engine
from tests.repl.repl_support import CTRL_D, drive

# -- reading queries -----------------------------------------------------------


def test_multi_line_query_ends_at_the_terminating_full_stop():
    s = drive("X = f(a,\r  b)\r.\r")
    assert s.out == "X = f(a, b).\n\n"
    assert s.err == ""
    assert s.top.session().history.get_strings() == ["X = f(a,\n  b)\n."]


@pytest.mark.parametrize("query, answer", [
    ("X = 'a. b'.\r", "X = 'a. b'.\n\n"),              # a '.' inside quotes does not end it
    ("X = 0'.\r.\r", "X = 46.\n\n"),                    # nor does the char code 0'.
    ("X = a /* c.\r*/.\r", "X = a.\n\n"),               # nor one in a block comment
    ("X = '=..'.\r", "X = (=..).\n\n"),
    ("X = 1.5.\r", "X = 1.5.\n\n"),
])
def test_full_stops_that_do_not_end_a_query(query, answer):
    s = drive(query)
    assert s.out == answer, s.err


def test_enter_after_an_open_quote_submits_and_reports_it():
    """A quote left open at the line end ends the clause there (see
    lang/clause_text.py): Enter does not wait for a closing quote."""
    s = drive("X = 'a.\rY = 1.\r")
    assert s.err.startswith("ERROR: <query>:1:5: syntax error: unterminated quoted text\n")
    assert s.out == "Y = 1.\n\n"
    assert s.top.session().history.get_strings() == ["X = 'a.", "Y = 1."]


def test_a_backslash_at_the_line_end_continues_quoted_text():
    s = drive("X = 'ab\\\rcd'.\r")
    assert (s.out, s.err) == ("X = abcd.\n\n", "")


def test_two_queries_on_one_line_run_in_order():
    s = drive("X = 1. Y = 2.\r")
    assert s.out == "X = 1.\n\nY = 2.\n\n"


def test_empty_lines_just_prompt_again():
    s = drive("\r\r  \rtrue.\r")
    assert s.out == "true.\n\n"


# -- answers -------------------------------------------------------------------


def test_semicolon_asks_for_more_answers_until_false():
    s = drive("member(X, [a,b,c]).\r;;")
    assert s.out == "X = a ;\nX = b ;\nX = c.\n\n"        # as SWI: member/2 leaves no choicepoint at the end
    s = drive("(X = a ; X = b ; X = c).\r;;;")
    assert s.out == "X = a ;\nX = b ;\nX = c.\n\n"
    s = drive("between(1, 2, X), true ; X = z.\r;;")
    assert s.out == "X = 1 ;\nX = 2 ;\nX = z.\n\n"
    s = drive("(X = a ; X = b), Y = X.\r;;")
    assert s.out.startswith("X = Y, Y = a ;\nX = Y, Y = b.")
    s = drive("append(X, _, [1]).\r;;")
    assert s.out == "X = [] ;\nX = [1] ;\nfalse.\n\n"


def test_space_is_like_semicolon_and_enter_stops():
    s = drive("member(X, [a,b,c]).\r \rtrue.\r")
    assert s.out == "X = a ;\nX = b .\n\ntrue.\n\n"


def test_full_stop_key_stops():
    s = drive("member(X, [a,b,c]).\r.")
    assert s.out == "X = a .\n\n"


def test_last_answer_without_choicepoint_ends_with_full_stop():
    s = drive("X = 1 ; X = 2.\r;")
    assert s.out == "X = 1 ;\nX = 2.\n\n"


def test_true_and_false_as_swi_prints_them():
    s = drive("true.\rfail.\r(true ; true).\r;(true ; fail).\r;")
    assert s.out == "true.\n\nfalse.\n\ntrue ;\ntrue.\n\ntrue ;\nfalse.\n\n"


def test_bindings_print_one_group_a_line():
    s = drive("X = 1, Y = f(Z), W = Y.\r")
    assert s.out == "X = 1,\nY = W, W = f(Z).\n\n"


def test_underscore_variables_are_not_shown():
    s = drive("_X = 1, Y = 2, _ = 3.\r")
    assert s.out == "Y = 2.\n\n"


def test_unbound_answer_variables_print_like_swi():
    s = drive("L = [_, _], L = [A|_].\rcopy_term(f(P, Q, P), C).\r")
    assert "L = [A, _]" in s.out
    assert "C = f(_A, _, _A)" in s.out


def test_unknown_action_key_asks_again():
    s = drive("member(X, [a,b]).\rx;")
    assert s.out == "X = a Unknown action: x (h for help)\nAction? ;\nX = b.\n\n"


def test_help_key_shows_the_actions_then_the_answer_again():
    s = drive("member(X, [a,b]).\rh\r")
    assert "Actions:" in s.out
    assert s.out.endswith("X = a .\n\n")


def test_program_output_then_answer_on_a_fresh_line():
    s = drive("write(hello).\rwrite(hi), nl.\r")
    assert s.out == "hello\ntrue.\n\nhi\ntrue.\n\n"


# -- errors --------------------------------------------------------------------


def test_an_error_then_a_good_query():
    s = drive("foo.\rX is 1/0.\rX = 1.\r")
    assert s.out == "X = 1.\n\n"
    assert "ERROR: Unknown procedure: foo/0" in s.err
    assert "zero_divisor" in s.err
    assert "Traceback" not in s.err + s.out


def test_a_syntax_error_shows_where_then_the_session_goes_on():
    s = drive("X = f(a b).\rY = 2.\r")
    assert s.out == "Y = 2.\n\n"
    lines = s.err.splitlines()
    assert lines[0].startswith("ERROR: <query>:1:")
    assert "syntax error" in lines[0]
    assert any(line.strip() == "ERROR:     X = f(a b)." for line in lines)
    assert any(line.rstrip().endswith("^") for line in lines)


def test_a_python_error_in_a_builtin_is_reported_without_traceback():
    e = Engine()

    @e.det("broken", 0)
    def _broken(e, a):
        raise ValueError("boom")

    s = drive("broken.\rtrue.\r", engine=e)
    assert "ERROR: broken/0: internal error: ValueError: boom" in s.err
    assert "Traceback" not in s.err
    assert s.out == "true.\n\n"


def test_inference_limit_stops_a_runaway_query_and_the_engine_stays_usable():
    e = Engine()
    e.consult_text("loop :- loop.")
    s = drive("loop.\rX = ok.\r", engine=e, inference_limit=5000)
    assert "inference limit of 5,000 exceeded" in s.err
    assert s.out == "X = ok.\n\n"


def test_the_limit_is_per_query():
    e = Engine()
    e.consult_text("count(0) :- !. count(N) :- M is N - 1, count(M).")
    s = drive("count(300).\rcount(300).\rcount(300).\r", engine=e, inference_limit=1000)
    assert s.out == "true.\n\n" * 3, s.err


# -- Ctrl-C and Ctrl-D ---------------------------------------------------------


def test_ctrl_c_during_a_runaway_query_returns_to_the_prompt():
    """A real SIGINT: a timer, armed by the query itself, interrupts the main
    thread while `repeat, fail` runs; the query stops, the next one runs."""
    e = Engine()
    fired = threading.Event()

    def interrupt():
        fired.set()
        _thread.interrupt_main()

    @e.det("arm_interrupt", 0)
    def _arm(e, a):
        threading.Timer(0.05, interrupt).start()
        return True

    # The limit is a safety net only: the test fails if it is what stopped the query.
    s = drive("arm_interrupt, repeat, fail.\rX = after.\r", engine=e, inference_limit=0)
    assert fired.is_set()
    assert "Execution Aborted" in s.err
    assert "inference limit" not in s.err
    assert s.out == "X = after.\n\n"


def test_keyboard_interrupt_inside_a_deep_recursion_is_clean():
    e = Engine()
    calls = {"n": 0}

    @e.det("tick", 0)
    def _tick(e, a):
        calls["n"] += 1
        if calls["n"] == 2000:
            raise KeyboardInterrupt
        return True

    e.consult_text("loop(N) :- tick, M is N + 1, loop(M).")
    s = drive("loop(0).\rX = 1.\r", engine=e)
    assert calls["n"] == 2000
    assert "Execution Aborted" in s.err
    assert s.out == "X = 1.\n\n"
    # The bindings of the stopped query are undone.
    assert e.trail == [] or all(getattr(v, "ref", None) is None for v in e.trail)


def test_ctrl_d_leaves():
    s = drive("X = 1.\r" + CTRL_D + "Y = 2.\r")
    assert s.rc == 0
    assert s.out == "X = 1.\n\n"


def test_ctrl_c_at_the_prompt_clears_the_line():
    s = drive("X = \x03Y = 2.\r")
    assert s.out == "Y = 2.\n\n"


def test_halt_leaves_with_its_code():
    s = drive("halt(3).\rX = 1.\r")
    assert s.rc == 3
    assert s.out == ""
    assert drive("halt.\r").rc == 0


def test_set_inference_limit_is_kept_for_later_queries():
    e = Engine()
    e.consult_text("loop :- loop.")
    s = drive("set_inference_limit(2000).\rloop.\r", engine=e)
    assert "inference limit of 2,000 exceeded" in s.err


# -- completion ----------------------------------------------------------------


def test_tab_completes_a_predicate_name():
    """Tab completes `msor` to `msort` (completion runs asynchronously, so the
    rest of the line is typed once the buffer shows the completion)."""
    from prompt_toolkit.input import create_pipe_input

    from tests.repl.repl_support import make_top

    with create_pipe_input() as inp:
        top, out, err = make_top(None, inp)
        buffer = top.session().default_buffer

        def type_rest():
            for _ in range(500):
                if buffer.text == "msort":
                    break
                threading.Event().wait(0.01)
            inp.send_text("([b,a], L).\r")
            inp.close()

        inp.send_text("msor\t")
        typist = threading.Thread(target=type_rest)
        typist.start()
        top.run()
        typist.join()
    assert out.getvalue() == "L = [a, b].\n\n", err.getvalue()


def test_completer_offers_predicates_frames_and_slots(tmp_path):
    from prompt_toolkit.completion import CompleteEvent
    from prompt_toolkit.document import Document

    from recall.repl.completion import RecallCompleter

    e = Engine()
    e.consult_file("tests/data/fig2_assemble_component.kb")
    e.consult_text("my_pred(1). my_pred(1, 2).")
    c = RecallCompleter(e)

    def names(text):
        return {x.text: x.display_meta_text for x in c.get_completions(Document(text), CompleteEvent())}

    assert names("?- my_p") == {"my_pred": "my_pred/1, my_pred/2"}
    assert "member" in names("memb")
    assert names("show_frame(assemble_c") == {"assemble_component": "frame"}
    assert "op_functionality" in names("get_value(assemble_component, op_f")
    assert names("X = 'memb") == {}        # not inside quotes
    assert names("X = Memb") == {}         # not variables


def test_the_prompt_highlights_with_pygments_prolog_lexer():
    from prompt_toolkit.lexers import PygmentsLexer
    from pygments.lexers import PrologLexer

    s = drive("")
    lexer = s.top.session().lexer
    assert isinstance(lexer, PygmentsLexer)
    assert lexer.pygments_lexer_cls is PrologLexer
