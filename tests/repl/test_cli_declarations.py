"""What each command declares -- its exit codes (EXIT_CODES beside its
register()) and its options (the shared ones from repl/options.py) -- is what
its --help prints and what docs/cli.md says, so that neither can drift from
the code. Every check is a function listing the disagreements it finds; the
last tests feed each one a deliberately wrong declaration, to show it fails."""
from __future__ import annotations

import argparse
import importlib
import re
from pathlib import Path

import pytest

from recall.repl import cli, exitcodes, options

DOCS = Path(__file__).resolve().parents[2] / "docs" / "cli.md"
NAMES = [cli.command_name(m) for m in cli.COMMANDS]

# Options that several commands take with a meaning of their own each, so
# that each command declares its own (anything else declared by two
# commands must come from repl/options.py).
DIFFERS = {
    "--plan": "sim runs the file as it is; supervise completes a prefix with the planner",
    "--render": "a PNG, a GIF or either, of a plan's timeline or of the cell",
    "--limit": "an inference limit per goal (run) or per query (repl); query's stops after N solutions",
    "--operator": "campaign defaults to planner and refuses ask",
    "--examples": "diagnose train's labelled failures, eval's held-out ones",
    "--envelope": "diagnose train writes it, eval reads it",
}


def parsers() -> dict[str, tuple[str, argparse.ArgumentParser]]:
    """'name' (or 'name sub' for diagnose's) -> (the command, its parser)."""
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for name, p in sub.choices.items():
        out[name] = (name, p)
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                out.update({f"{name} {n}": (name, q) for n, q in action.choices.items()})
    return out


def declared(name: str) -> exitcodes.ExitCodes:
    return importlib.import_module(cli.command_module(name)).EXIT_CODES


def help_codes(text: str) -> set[str]:
    """The codes an --help's `exit codes:` epilog lists ('N': halt/1's)."""
    epilog = re.split(r"^exit codes:\n", text, maxsplit=1, flags=re.M)[1]
    return {m.group(1) for m in re.finditer(r"^  (\d+|N) ", epilog, re.M)}


def docs_section(name: str, docs: str) -> str:
    """The text of `### \\`recall NAME ...` up to the next heading."""
    m = re.search(rf"^### `recall {name}\b.*?(?=^#)", docs + "\n#", re.M | re.S)
    assert m, f"docs/cli.md has no section for recall {name}"
    return m.group(0)


def docs_codes(section: str) -> set[str]:
    """The codes of a section's `| exit | meaning |` table."""
    table = section.split("| exit | meaning |\n| --- | --- |\n", 1)
    if len(table) < 2:
        return set()
    return set(re.findall(r"^\| (\d+|N) \|", table[1].split("\n\n", 1)[0], re.M))


def own_codes(codes: exitcodes.ExitCodes) -> set[str]:
    return {str(c) for c in codes.own()} | ({"N"} if codes.halt else set())


def code_drift(name: str, codes: exitcodes.ExitCodes, help_text: str, docs: str) -> list[str]:
    problems = []
    every = {str(c) for c in exitcodes.EVERY_COMMAND}
    if help_codes(help_text) != own_codes(codes) | every:
        problems.append(f"{name} --help lists {sorted(help_codes(help_text))}, "
                        f"its EXIT_CODES {sorted(own_codes(codes) | every)}")
    in_docs = docs_codes(docs_section(name.split()[0], docs))
    if in_docs != own_codes(codes):
        problems.append(f"docs/cli.md lists {sorted(in_docs)} for {name}, its EXIT_CODES {sorted(own_codes(codes))}")
    if not {exitcodes.OK, exitcodes.USAGE} <= set(codes.own()):
        problems.append(f"{name}: every command can end with 0 and (argparse) 2")
    return problems


def key(action: argparse.Action) -> str:
    """An option by its long spelling, a positional by its dest."""
    return max(action.option_strings, key=len) if action.option_strings else action.dest


def arguments(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]


def option_drift(commands: dict[str, argparse.ArgumentParser]) -> list[str]:
    """Shared options with another help text than repl/options.py's, and
    options two commands declare by hand."""
    problems = []
    memory = options.MEMORY_HELP.format(_default_memory())
    by_hand: dict[str, list[str]] = {}
    for name, p in commands.items():
        for a in arguments(p):
            k = key(a)
            if k in options.SHARED_HELP:
                if a.help not in options.SHARED_HELP[k]:
                    problems.append(f"{name} {k}: help {a.help!r} is not repl/options.py's")
            elif k == "--memory":
                if a.help != memory:
                    problems.append(f"{name} --memory: help {a.help!r} is not repl/options.py's")
            elif a.option_strings:
                by_hand.setdefault(k, []).append(name)
    for k, names in sorted(by_hand.items()):
        if len(names) > 1 and k not in DIFFERS:
            problems.append(f"{k} is declared by hand in {', '.join(names)}: add it to repl/options.py")
    return problems


def _default_memory() -> str:
    from recall.lang.memory import default_limit, format_size
    return format_size(default_limit())


def undocumented(name: str, p: argparse.ArgumentParser, docs: str) -> list[str]:
    """The options of a command's parser that its docs/cli.md section does not name."""
    section = docs_section(name.split()[0], docs)
    missing = []
    for a in arguments(p):
        words = a.option_strings or [a.metavar or a.dest.upper()]
        if not any(re.search(rf"(?<![\w.-]){re.escape(w)}(?![\w-])", section) for w in words):
            missing.append(f"recall {name} {'/'.join(words)}")
    return missing


# -- the checks on the real commands ------------------------------------------------

@pytest.fixture(scope="module")
def every_parser():
    return parsers()


@pytest.fixture(scope="module")
def docs():
    return DOCS.read_text(encoding="utf-8")


@pytest.mark.parametrize("name", NAMES)
def test_every_command_declares_its_exit_codes(name):
    assert isinstance(declared(name), exitcodes.ExitCodes), name


def test_help_docs_and_declarations_agree_on_the_exit_codes(every_parser, docs):
    problems = []
    for name, (command, p) in every_parser.items():
        problems += code_drift(name, declared(command), p.format_help(), docs)
    assert problems == []


def test_shared_options_have_one_help_text_everywhere(every_parser):
    assert option_drift({name: p for name, (_, p) in every_parser.items()}) == []


def test_every_option_of_every_command_is_in_the_docs(every_parser, docs):
    missing = [m for name, (_, p) in every_parser.items() for m in undocumented(name, p, docs)]
    assert missing == []


def test_the_shared_options_table_names_what_options_py_declares(docs):
    table = docs.split("### Options several commands share", 1)[1].split("\n\n", 2)[1]
    for k in [*options.SHARED_HELP, "--memory"]:
        assert (k if k.startswith("--") else "SITUATION.kb") in table, k


# -- the checks can fail ------------------------------------------------------------

def test_a_wrong_declaration_is_caught(monkeypatch, docs):
    """supervise declared without its exit 4: the help follows the
    declaration, docs/cli.md does not; a help not built from the
    declaration is caught too."""
    real = declared("supervise")
    wrong = exitcodes.ExitCodes(*[(c, m) for c, m in real.meanings.items() if c != exitcodes.UNRECOVERABLE])
    monkeypatch.setattr(importlib.import_module("recall.repl.cmd_supervise"), "EXIT_CODES", wrong)
    help_text = parsers()["supervise"][1].format_help()
    assert code_drift("supervise", wrong, help_text, docs) == [
        "docs/cli.md lists ['0', '1', '2', '4', '5', '6', '7', '8'] for supervise, its EXIT_CODES ['0', '1', '2', "
        "'5', '6', '7', '8']"]
    assert code_drift("supervise", real, help_text, docs) == [
        "supervise --help lists ['0', '1', '130', '141', '143', '2', '5', '6', '7', '70', '8'], "
        "its EXIT_CODES ['0', '1', '130', '141', '143', '2', '4', '5', '6', '7', '70', '8']"]
    no_usage = exitcodes.ExitCodes((exitcodes.OK, "done"))
    assert "every command can end with 0 and (argparse) 2" in code_drift("supervise", no_usage, help_text, docs)[-1]
    with pytest.raises(ValueError):
        exitcodes.ExitCodes((exitcodes.INTERNAL, "a command cannot choose 70"))


def test_an_option_declared_by_hand_is_caught():
    def command(add):
        p = argparse.ArgumentParser()
        add(p)
        return p

    good = {"a": command(options.add_kb), "b": command(options.add_kb)}
    assert option_drift(good) == []
    drifted = command(lambda p: p.add_argument("--kb", action="append", default=[], help="consult FILE first"))
    assert option_drift({**good, "c": drifted}) == ["c --kb: help 'consult FILE first' is not repl/options.py's"]
    twice = {n: command(lambda p: p.add_argument("--budget", type=int, help="nodes")) for n in "ab"}
    assert option_drift(twice) == ["--budget is declared by hand in a, b: add it to repl/options.py"]


def test_an_undocumented_option_is_caught(every_parser, docs):
    _, p = every_parser["plan"]
    assert undocumented("plan", p, docs) == []
    p = argparse.ArgumentParser()
    p.add_argument("--no-such-option")
    p.add_argument("--strategy")          # documented for plan
    assert undocumented("plan", p, docs) == ["recall plan --no-such-option"]


def test_the_orders_and_heuristics_the_cli_offers_are_the_searchs():
    from recall.kb.episodes.recovery import DEFAULT_ORDER, ORDERS
    from recall.kb.planning.heuristics import HEURISTICS
    from recall.repl import options
    assert options.ORDERS == ORDERS and options.ORDERS[0] == DEFAULT_ORDER
    assert options.HEURISTICS == HEURISTICS and options.HEURISTICS[0] == "kb"
