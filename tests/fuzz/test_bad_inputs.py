"""Every file-taking argument of every command, given every kind of bad
file: a clear error (exit 2) or a clean answer, never a traceback, a hang or
a crash signal. A failure known to be in a file another developer owns
(known.py) is set aside here; test_known_failures.py pins it."""
from __future__ import annotations

import argparse

import pytest

from recall.repl import exitcodes

from .forkrun import Case, run_all
from .inputs import FUZZED, command_parsers
from .known import known_cause

BAD_FILES = ["junk.bin", "latin1.pl", "bom.pl", "empty.pl", "syntax.pl", "a_directory", "missing", "halt.pl"]
PLAN_FILES = ["broken.json", "wrong.json", "ops.txt"]           # for options that read a plan

# Arguments that make a run possible at all, and keep it short: the
# positionals by dest, then options.
BASE: dict[str, tuple[dict[str, str], list[str]]] = {
    "run": ({"files": "{good.pl}"}, ["-g", "true"]),
    "query": ({"goal": "true"}, []),
    "plan": ({}, ["--max-expansions", "50"]),
    "pddl": ({"outdir": "out"}, []),
    "learn": ({"situation": "{training.kb}"}, []),
    "recover": ({"situation": "{situation.kb}"}, ["--budget", "40"]),
    "sim": ({}, ["--plan", "{plan.json}"]),
    "repl": ({}, ["--no-kb"]),
}


def _file_slots() -> list[tuple[str, argparse.Action]]:
    slots = []
    for name, p in command_parsers().items():
        if name not in FUZZED:
            continue
        for a in p._actions:
            words = f"{a.metavar or ''} {a.dest}".lower()
            if a.nargs != 0 and not isinstance(a, argparse._HelpAction) and any(
                    w in words for w in ("file", "situation", "store", "plan", ".kb", "render")):
                slots.append((name, a))
    return slots


def _argv(name: str, action: argparse.Action, path: str, files) -> list[str]:
    def fill(word: str) -> str:
        return str(files[word[1:-1]]) if word.startswith("{") else word
    positionals, options = BASE.get(name, ({}, []))
    positionals = {dest: fill(v) for dest, v in positionals.items()}
    options = [fill(w) for w in options]
    if action.option_strings:
        flag = action.option_strings[-1]
        if flag in options:                  # the bad file replaces the base's value
            at = options.index(flag)
            del options[at:at + 2]
        options += [flag, path]
    else:
        positionals[action.dest] = path
    return [name, *positionals.values(), *options]


def _cases(files, sandbox):
    cases, keys = [], []
    for name, action in _file_slots():
        slot = action.option_strings[-1] if action.option_strings else action.dest
        for bad in BAD_FILES + (PLAN_FILES if slot == "--plan" else []):
            # a missing path of its own: a command that writes (a store, --render) may create it
            path = f"{files[bad]}-{len(cases)}" if bad == "missing" else str(files[bad])
            keys.append((name, slot, bad))
            cases.append(Case(_argv(name, action, path, files), env=sandbox["env"],
                              cwd=sandbox["cwd"], timeout=60))
    return keys, cases


@pytest.fixture(scope="module")
def outcomes(files, sandbox):
    keys, cases = _cases(files, sandbox)
    return dict(zip(keys, run_all(cases, jobs=2)))


def test_the_matrix_covers_every_file_argument(outcomes):
    slots = {(k[0], k[1]) for k in outcomes}
    for must in [("run", "files"), ("query", "--kb"), ("plan", "--kb"), ("learn", "situation"),
                 ("recover", "--store"), ("sim", "--plan"), ("repl", "files"), ("pddl", "--situation")]:
        assert must in slots


def test_every_bad_file_is_a_clear_error_or_a_clean_answer(outcomes):
    failures = [o.describe() for o in outcomes.values() if o.problems() and not known_cause(o)]
    assert not failures, "\n\n".join(failures)
    for key, o in outcomes.items():
        if o.rc == exitcodes.USAGE:
            assert o.err.strip(), key          # an error says what is wrong
