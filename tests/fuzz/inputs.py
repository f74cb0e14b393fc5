"""What the fuzz suite feeds recall: files of every kind (binary junk,
Latin-1 text, a BOM, syntax errors, a directory, a missing path), option
values at and past their limits, and query text built from Prolog tokens,
the engine's own builtins, and raw bytes."""
from __future__ import annotations

import argparse
import json
import random
from pathlib import Path

from hypothesis import strategies as st

from recall.kb import KB_DIR
from recall.repl import cli

ROOT = Path(__file__).resolve().parents[2]

# Commands the random argv is drawn over. Left out, their own tests drive
# them: demo runs the whole story (~15 s); diagnose trains on campaigns of
# hundreds of runs and writes the shipped model by default; campaign runs
# as many products as --products says (the value pool reaches billions);
# supervise runs a whole product, recoveries included; cell serves until
# it is stopped (`cell serve`, a server: tests/repl/test_cell_cli.py); fleet
# runs as many products on as many processes as it is told.
NOT_FUZZED = {"demo", "diagnose", "campaign", "supervise", "cell", "fleet"}
FUZZED = [cli.command_name(m) for m in cli.COMMANDS if cli.command_name(m) not in NOT_FUZZED]


def make_files(where: Path) -> dict[str, Path]:
    """The file pool, written once per session."""
    rng = random.Random(14)
    where.mkdir(parents=True, exist_ok=True)
    files = {
        "junk.bin": bytes(rng.randrange(256) for _ in range(3000)),
        "latin1.pl": "couleur(rouge).\nnom('caf\u00e9', 'na\u00efve').\n".encode("latin-1"),
        "good.pl": b"p(1).\np(2).\nq(X) :- p(X), X > 1.\n",
        "bom.pl": b"\xef\xbb\xbfp(1).\n",
        "empty.pl": b"",
        "syntax.pl": b"p(1).\nq(X :- p(X).\n",
        "halt.pl": b":- initialization(halt(3)).\n",
        "nul.pl": b"p(\x00).\n",
        "plan.json": (ROOT / "tests" / "sim" / "nominal_plan.json").read_bytes(),
        "broken.json": b'{"plan": ["pick(scara, gp_1, o1)", ',
        "wrong.json": json.dumps({"plan": [1, 2, None]}).encode(),
        "ops.txt": b"get_tool(scara, gp_1, tp_1)\n% comment\n\nnot_an_op(x)\n",
        "situation.kb": (KB_DIR / "situations" / "defective_peg.kb").read_bytes(),
        "training.kb": (KB_DIR / "situations" / "fig4_defective_sp1.kb").read_bytes(),
        "store.sqlite": bytes(rng.randrange(256) for _ in range(4096)),
        "long_line.pl": b"p(" + b"a," * 20000 + b"a).\n",
    }
    paths = {}
    for name, data in files.items():
        path = where / name
        path.write_bytes(data)
        paths[name] = path
    (where / "a_directory").mkdir(exist_ok=True)
    paths["a_directory"] = where / "a_directory"
    paths["missing"] = where / "no" / "such" / "file.pl"
    return paths


INTS = ["0", "1", "-1", "3", "50", "2147483648", "99999999999999999999999", "-5"]
BAD_INTS = ["1e3", "nan", "inf", "abc", "", "0x10", " 7"]
TEXTS = ["true", "fail", "X = 1", "member(X, [a, b])", "foo(", "'unterminated", "X is 1/0",
         "atom_length(X, Y)", "between(1, 3, X)", "halt(4)", "throw(oops)", "length(L, 2)",
         "cranfield", "nosuchproblem", "defective:sp1@cb1", "obstacle:0.1,0.2", "toolbreak:gp_1",
         "jam:nosuch", "collision:op=0", "slip:op=-1", "defective:", "garbage", "%", "",
         "caf\u00e9", "\u2603 snow", "-", "--", "X = f(X)", "1 + ", "...",
         "X = 'caf\udce9'", "\udcff\udcfe"]      # bytes that are not UTF-8, as argv decodes them


def path_values(files: dict[str, Path]) -> st.SearchStrategy[str]:
    return st.sampled_from(sorted(str(p) for p in files.values()))


def _kind(action: argparse.Action) -> str:
    """What values an option takes: int, path or text (from its type and metavar)."""
    if action.type is int or action.type is float:
        return "int"
    words = f"{action.metavar or ''} {action.dest}".lower()
    if any(w in words for w in ("file", "path", "situation", "outdir", "store", "plan", "render", ".kb")):
        return "path"
    return "text"


def _value(action: argparse.Action, files: dict[str, Path]) -> st.SearchStrategy[str]:
    if action.choices:
        return st.one_of(st.sampled_from(sorted(map(str, action.choices))), st.sampled_from(TEXTS))
    kind = _kind(action)
    pools = {"int": st.sampled_from(INTS), "path": path_values(files), "text": st.sampled_from(TEXTS)}
    # mostly the right kind, now and then anything (argparse's errors are cheap to reach)
    return st.one_of(*[pools[kind]] * 6, st.sampled_from(BAD_INTS + INTS + TEXTS), st.text(max_size=12))


def command_parsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _words(action: argparse.Action, files: dict[str, Path]) -> st.SearchStrategy[list[str]]:
    value = _value(action, files)
    if not action.option_strings:                         # a positional
        counts = {None: (1, 1), "?": (0, 1), "*": (0, 2), "+": (1, 2)}.get(action.nargs, (1, 1))
        return st.lists(value, min_size=counts[0], max_size=counts[1])
    flag = st.sampled_from(action.option_strings)
    if action.nargs == 0:
        return flag.map(lambda f: [f])
    return st.tuples(flag, value).map(list)


@st.composite
def argv(draw, files: dict[str, Path]) -> list[str]:
    """A random command line: a command, some of its options in any order
    with values of every kind, sometimes an unknown option or a missing
    positional, and the global flags."""
    parsers = command_parsers()
    name = draw(st.sampled_from(FUZZED))
    p = parsers[name]
    actions = [a for a in p._actions if not isinstance(a, argparse._HelpAction)]
    positionals = [a for a in actions if not a.option_strings]
    optionals = [a for a in actions if a.option_strings]
    words: list[str] = []
    for a in positionals:
        if draw(st.integers(0, 19)) > 0:                  # now and then one is left out
            words += draw(_words(a, files))
    chosen = draw(st.lists(st.sampled_from(optionals), max_size=4)) if optionals else []
    for a in chosen:
        at = draw(st.integers(0, len(words)))
        words[at:at] = draw(_words(a, files))
    if draw(st.integers(0, 19)) == 0:
        words.insert(draw(st.integers(0, len(words))), draw(st.sampled_from(["--nosuch", "-Z", "--json=1"])))
    if name == "recover":           # the unguided baseline's default budget runs a minute: bound it
        words += ["--budget", draw(st.sampled_from(["0", "1", "40"]))]
    if name == "plan" and "--max-expansions" not in words:
        words += ["--max-expansions", draw(st.sampled_from(["1", "200", "5000"]))]
    front = draw(st.lists(st.sampled_from(["-q", "-v", "--debug"]), max_size=1))
    return front + [name] + words


# -- query text ----------------------------------------------------------------------

TOKENS = ["X", "Y", "_", "_Z", "a", "foo", "[]", "'[|]'", "'q a'", "\"str\"", "0'a", "0x1F", "1.5e3",
          "-7", "99999999999999999999", "(", ")", "[", "]", "{", "}", "|", ",", ";", "->", ":-",
          "\\+", "=", "is", "+", "-", "*", "/", "^", "**", "mod", "=..", "==", "@<", "!", "f(", "g(X,",
          " ", "\n", "%c\n", "/*", "*/", "true", "fail", "."]


@st.composite
def builtin_call(draw, names: list[tuple[str, int]]) -> str:
    name, arity = draw(st.sampled_from(names))
    args = draw(st.lists(st.sampled_from(["X", "_", "a", "1", "-1", "[]", "[a|T]", "f(X)", "\"s\"",
                                          "0.5", "foo(bar, Baz)", "[1,2,3]", "Y"]),
                         min_size=arity, max_size=arity))
    quoted = name if name.isidentifier() and name[0].islower() else "'" + name.replace("'", "''") + "'"
    return f"{quoted}({', '.join(args)})" if arity else quoted


def query_text(names: list[tuple[str, int]]) -> st.SearchStrategy[bytes]:
    """Lines of piped input: builtin calls, token soup, Unicode text, raw bytes."""
    goal = st.one_of(
        st.lists(builtin_call(names), min_size=1, max_size=3).map(", ".join),
        st.lists(st.sampled_from(TOKENS), max_size=12).map(" ".join),
        st.text(max_size=30),
    )
    clause = st.one_of(goal.map(lambda g: (g + ".\n").encode()),
                       goal.map(lambda g: g.encode()),                   # no end: runs into the next
                       st.binary(max_size=40),
                       goal.map(lambda g: (g + ".\n").encode("utf-8").replace(b"a", b"\xe9")))
    return st.lists(clause, min_size=1, max_size=6).map(b"".join)
