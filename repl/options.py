"""The options several `recall` commands take, each declared once.

A command that takes `--kb`, `--store`, `--memory`, ... adds it with the
helper here, so every command parses it alike and its --help says the same
words (tests/repl/test_cli_declarations.py checks that no command declares
one of these on its own). Options whose meaning differs from command to
command (`--plan`, `--render`, `--limit`, `--operator`) stay with their
command. Importing this module costs nothing beyond argparse: every
command's parser is built from it, even `recall query`'s.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

KB_HELP = "consult FILE after the shipped kb (repeatable): a product of your own, say"
NO_KB_HELP = "do not load the shipped Cranfield kb"
PROBLEM_HELP = "the problem (product) to work on (default: the kb's default_problem/1, cranfield)"
STORE_HELP = "episode store (default: $RECALL_STORE, else recall/episodes.sqlite in $XDG_DATA_HOME or ~/.local/share)"
TEMPORARY_STORE_HELP = "episode store (default: a fresh temporary one; $RECALL_STORE is not used)"
SEED_HELP = "seed of the sensor noise, the fault timing and the fault draws (default %(default)s)"
FAULT_HELP = "inject a fault (repeatable; the specs are below)"
SITUATION_HELP = ("a failure situation file: failure_situation/4, plan_before_failure/3 and, to learn "
                  "from, recovery_demonstration/2")
SITUATION_ID_HELP = "the situation's id, when the file holds several"
JSON_HELP = "print the result as JSON on stdout, nothing else there (docs/cli.md lists its keys)"
ORDER_HELP = ("the guided search's node order: f (the default: g + h first, the skeleton breaking ties; the kb's "
              "admissible estimate finds the plan with fewest nodes) or paper (the paper's section 4: the shortest "
              "skeleton rest, the shortest plan, the highest feature similarity, the estimate last)")
# kb.episodes.recovery.ORDERS, spelled here so that building a parser loads no kb
# (tests/repl/test_cli_declarations.py checks that the two agree)
ORDERS = ("f", "paper")
HEURISTIC_HELP = ("the searches' estimate: kb (the kb's admissible estimate, the default), ff (FF's relaxed plan) "
                  "or add (h_add), both from the ground task alone and not proved optimal, or blind (0: uniform "
                  "cost, optimal)")
HEURISTICS = ("kb", "ff", "add", "blind")      # kb.planning.heuristics.HEURISTICS (the test checks they agree)
MODEL_HELP = "the diagnosis model file (default: the shipped one), read as data: its facts and node frames only"
CELL_HELP = ("drive a remote cell over OPC UA instead of the in-process one, e.g. opc.tcp://127.0.0.1:4840, "
             "or opc.tcp://USER@HOST:PORT for a cell that asks for a user name and password "
             "(`recall cell serve`, or a controller serving docs/cell.md's address space; needs "
             "pip install 'recall[opcua]'); its faults and seed are the server's")
CELL_TIMEOUT_HELP = "seconds to wait for the remote cell's answer to one call before the cell is lost (default 10)"
CELL_CERTIFICATE_HELP = "with --cell: this client's certificate (PEM or DER), for Basic256Sha256 Sign&Encrypt"
CELL_PRIVATE_KEY_HELP = "with --cell: this client's private key (PEM), for Basic256Sha256 Sign&Encrypt"
CELL_SERVER_CERTIFICATE_HELP = ("with --cell: the certificate the server must present (pinned: any other is "
                                "refused); needed with --cell-certificate")
CELL_PASSWORD_FILE_HELP = ("with --cell opc.tcp://USER@HOST:PORT: the file whose first line is USER's password "
                           "(readable by its owner only; default: $RECALL_CELL_PASSWORD)")
MEMORY_HELP = "memory budget, e.g. 512M or 4G (default {}: a quarter of the machine, at most 1.5 GiB; 0 = none)"

# Each shared option and the help texts it may have (--store two: the
# commands that keep what they learn, and those that start afresh).
# the product runs of campaign and fleet
PRODUCTS_HELP = "how many products (a fleet's over all its cells)"
FAULT_KINDS_HELP = ("comma-separated fault kinds to draw from (defective, slip, collision, obstacle, "
                    "toolbreak, jam, empty, or all; default defective,slip,collision)")
FAULTS_PER_PRODUCT_HELP = ("faults injected into each product (default 1): the first drawn as for one; with K >= 2 "
                           "the second a collision timed for the recovery of the first (its second operation), the "
                           "others drawn across the kinds")
PLOT_HELP = "draw the learning curve (a fleet's beside one cell's alone)"
SHARED_HELP: dict[str, tuple[str, ...]] = {
    "--products": (PRODUCTS_HELP,), "--faults": (FAULT_KINDS_HELP,),
    "--faults-per-product": (FAULTS_PER_PRODUCT_HELP,), "--plot": (PLOT_HELP,),
    "--kb": (KB_HELP,), "--no-kb": (NO_KB_HELP,), "--problem": (PROBLEM_HELP,),
    "--store": (STORE_HELP, TEMPORARY_STORE_HELP), "--seed": (SEED_HELP,), "--fault": (FAULT_HELP,),
    "situation": (SITUATION_HELP,), "--id": (SITUATION_ID_HELP,), "--json": (JSON_HELP,),
    "--order": (ORDER_HELP,), "--heuristic": (HEURISTIC_HELP,), "--model": (MODEL_HELP,),
    "--cell": (CELL_HELP,), "--cell-timeout": (CELL_TIMEOUT_HELP,), "--cell-certificate": (CELL_CERTIFICATE_HELP,),
    "--cell-private-key": (CELL_PRIVATE_KEY_HELP,), "--cell-server-certificate": (CELL_SERVER_CERTIFICATE_HELP,),
    "--cell-password-file": (CELL_PASSWORD_FILE_HELP,),
}


def add_product_runs(p: argparse.ArgumentParser) -> None:
    """--products, --faults, --faults-per-product and --plot of campaign and fleet."""
    p.add_argument("--products", type=int, required=True, metavar="N", help=PRODUCTS_HELP)
    p.add_argument("--faults", metavar="KINDS", default="defective,slip,collision", help=FAULT_KINDS_HELP)
    p.add_argument("--faults-per-product", type=int, default=1, metavar="K", help=FAULTS_PER_PRODUCT_HELP)
    p.add_argument("--plot", metavar="FILE.png", help=PLOT_HELP)


def add_kb(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kb", metavar="FILE", action="append", default=[], help=KB_HELP)


def add_no_kb(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-kb", action="store_true", help=NO_KB_HELP)


def add_problem(p: argparse.ArgumentParser) -> None:
    """None when not given: the command asks the kb's default_problem/1,
    which only the loaded kb knows."""
    p.add_argument("--problem", metavar="NAME", type=problem_name, default=None, help=PROBLEM_HELP)


def problem_name(text: str) -> str:
    """A problem's name as the kb's atom has it: `my plug` as typed, or
    written as the kb writes it, quotes and all (`'my plug'`)."""
    if len(text) >= 2 and text[0] == text[-1] == "'":
        from recall.lang import PrologSyntaxError, read_term
        from recall.lang.terms import Atom
        try:
            term, _ = read_term(text)
        except PrologSyntaxError:
            return text
        if type(term) is Atom:
            return term.name
    return text


def add_store(p: argparse.ArgumentParser, temporary: bool = False) -> None:
    """None when not given. `temporary`: the command (demo, campaign) starts
    from an empty store of its own unless one is named, so that a run shows
    what it learns itself."""
    p.add_argument("--store", metavar="PATH", help=TEMPORARY_STORE_HELP if temporary else STORE_HELP)


def at_least(least: int) -> Any:
    """An argparse type: an integer >= `least` (else exit 2 naming the option)."""
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"must be at least {least}, not {value}")
        return value
    check.__name__ = "int"
    return check


def add_seed(p: argparse.ArgumentParser, default: int) -> None:
    """The default differs by command (a demo's story, a held-out campaign
    disjoint from training); the help prints it. Not negative: Python's
    random.Random(-N) is random.Random(N), so --seed -N would replay N."""
    p.add_argument("--seed", metavar="N", type=at_least(0), default=default, help=SEED_HELP)


def add_fault(p: argparse.ArgumentParser) -> None:
    """The command's epilog lists the specs (recall.sim.faults.FAULT_HELP)."""
    p.add_argument("--fault", metavar="SPEC", action="append", default=[], help=FAULT_HELP)


def add_situation(p: argparse.ArgumentParser) -> None:
    """The failure situation a command reads, and which one of the file's."""
    p.add_argument("situation", metavar="SITUATION.kb", help=SITUATION_HELP)
    p.add_argument("--id", help=SITUATION_ID_HELP)


def add_order(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", choices=ORDERS, default=ORDERS[0], help=ORDER_HELP)


def add_heuristic(p: argparse.ArgumentParser) -> None:
    p.add_argument("--heuristic", choices=HEURISTICS, default=HEURISTICS[0], help=HEURISTIC_HELP)


def add_model(p: argparse.ArgumentParser) -> None:
    """The diagnosis model a command diagnoses with (supervise) or scores (diagnose eval)."""
    p.add_argument("--model", metavar="FILE.kb", help=MODEL_HELP)


def add_cell(p: argparse.ArgumentParser, many: bool = False) -> None:
    """A remote cell (repl/cell_wiring.remote_cell connects to it); `many`:
    --cell repeated, one URL per cell (recall fleet)."""
    if many:
        p.add_argument("--cell", metavar="URL", action="append", help=CELL_HELP)
    else:
        p.add_argument("--cell", metavar="URL", help=CELL_HELP)
    p.add_argument("--cell-timeout", metavar="SECONDS", type=positive_seconds, default=10.0, help=CELL_TIMEOUT_HELP)
    p.add_argument("--cell-certificate", metavar="FILE", help=CELL_CERTIFICATE_HELP)
    p.add_argument("--cell-private-key", metavar="FILE", help=CELL_PRIVATE_KEY_HELP)
    p.add_argument("--cell-server-certificate", metavar="FILE", help=CELL_SERVER_CERTIFICATE_HELP)
    p.add_argument("--cell-password-file", metavar="FILE", help=CELL_PASSWORD_FILE_HELP)


def positive_seconds(text: str) -> float:
    """An argparse type: a finite number of seconds above 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not 0 < value < 1e6:
        raise argparse.ArgumentTypeError(f"must be above 0 (and below 1e6), not {text}")
    return value


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help=JSON_HELP)


def add_memory(p: argparse.ArgumentParser) -> None:
    """--memory for the commands that run a program (run, query, repl) or a
    search (plan, recover, supervise, campaign, diagnose): the process's
    budget (recall.lang.memory), set by apply_memory as the command starts."""
    from recall.lang.memory import default_limit, format_size
    p.add_argument("--memory", metavar="SIZE", default=None, help=MEMORY_HELP.format(format_size(default_limit())))


def apply_memory(args: argparse.Namespace) -> bool:
    """Set the process's memory budget from --memory; False (said) for a bad size."""
    from recall.lang.memory import apply_budget
    try:
        apply_budget(args.memory)
    except ValueError as exc:
        print(f"recall: --memory: {exc}", file=sys.stderr)
        return False
    return True


def error_text(exc: BaseException) -> str:
    """An error's one-line text for a command's message; the memory budget
    reached (a search's MemoryError, a program's resource_error(memory)) is
    said as resource_error(memory) with the budget and how to raise it."""
    from recall.lang.memory import exceeded_message, out_of_memory
    return exceeded_message() if out_of_memory(exc) else str(exc)
