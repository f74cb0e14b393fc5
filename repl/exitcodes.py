"""The exit codes every `recall` command uses, listed once so that `recall
--help`, each command's help, docs/cli.md and the commands agree and a script
can tell an answer from a crash.

Each command module declares the codes it ends with, and what each means
for it, as `EXIT_CODES = ExitCodes(...)` beside its `register()`: the
command's --help prints that declaration, and
tests/repl/test_cli_declarations.py holds it against docs/cli.md."""
from __future__ import annotations

from collections.abc import Iterable

OK = 0               # done: the goal held, the plan was found, the product completed
FAILED = 1           # a clean negative answer: goal false, no plan, run stopped on a failure
USAGE = 2            # bad usage or bad input (file, syntax, kb, option values, episode store)
NEED_DEMONSTRATION = 3   # recovery needs an operator's demonstration and none was given
UNRECOVERABLE = 4    # a failure could not be recovered (no episode, no operator)
NO_RECOVERY = 5      # provably no recovery exists (a resource is missing)
NOT_STORED = 6       # the run completed, but a recovery it learned could not be stored
CELL_LOST = 7        # the link to a remote cell (--cell) failed during the run: the product stopped
STORE_LOST = 8       # the episode store could not be read during the run (past RECALL_STORE_TIMEOUT): stopped
INTERNAL = 70        # an internal error (EX_SOFTWARE): a bug in recall, please report it
INTERRUPTED = 130    # Ctrl-C (128 + SIGINT)
TERMINATED = 143     # SIGTERM (128 + SIGTERM): stopped as by Ctrl-C
BROKEN_PIPE = 141    # the reader of stdout went away (128 + SIGPIPE, as `seq 9999999 | head -1`)

TABLE = [
    (OK, "success"),
    (FAILED, "false / failed / no plan"),
    (USAGE, "usage or input error (bad file, syntax, option value, episode store)"),
    (NEED_DEMONSTRATION, "a demonstration is needed"),
    (UNRECOVERABLE, "unrecoverable failure"),
    (NO_RECOVERY, "no recovery exists"),
    (NOT_STORED, "completed, but a learned episode could not be stored (stderr says why)"),
    (CELL_LOST, "cell lost: the remote cell (--cell) stopped answering, or answered garbage, during the run"),
    (STORE_LOST, "store lost: the episode store could not be read during the run (RECALL_STORE_TIMEOUT)"),
    (INTERNAL, "internal error (a bug; the traceback is shown with --debug)"),
    (INTERRUPTED, "interrupted (Ctrl-C)"),
    (TERMINATED, "terminated (SIGTERM), stopped as by Ctrl-C"),
    (BROKEN_PIPE, "standard output was closed early (e.g. `| head`); ends quietly"),
]


def help_text(codes: Iterable[int] | None = None) -> str:
    """The table (or the rows of `codes`) as an --help epilog."""
    wanted = None if codes is None else set(codes)
    rows = [(code, what) for code, what in TABLE if wanted is None or code in wanted]
    return "exit codes:\n" + "\n".join(f"  {code:<4}{what}" for code, what in rows)


# No command chooses these: the command line ends any command with them.
EVERY_COMMAND = (INTERNAL, INTERRUPTED, BROKEN_PIPE, TERMINATED)
HALT_MEANING = "the code the goal or a consulted file gave halt/1"


class ExitCodes:
    """The exit codes one command ends with, each with its meaning there.
    `halt`: the command runs the user's goals, so it can also end with the
    code given to halt/1 (any number)."""

    def __init__(self, *meanings: tuple[int, str], halt: bool = False) -> None:
        known = {code for code, _ in TABLE}
        for code, _ in meanings:
            if code not in known or code in EVERY_COMMAND:
                raise ValueError(f"exit code {code}: not a command's own code in exitcodes.TABLE")
        self.meanings = dict(sorted(meanings))
        self.halt = halt

    def own(self) -> list[int]:
        """The codes the command itself returns."""
        return list(self.meanings)

    def codes(self) -> list[int]:
        """Every code the command can end with (halt/1's aside)."""
        return sorted(set(self.meanings) | set(EVERY_COMMAND))

    def help_text(self) -> str:
        """The command's --help epilog: its own codes, then those every command has."""
        rows = [(str(code), what) for code, what in self.meanings.items()]
        rows += [("N", HALT_MEANING)] if self.halt else []
        rows += [(str(code), what) for code, what in TABLE if code in EVERY_COMMAND]
        return "exit codes:\n" + "\n".join(f"  {code:<4}{what}" for code, what in rows)


# What a command that declares nothing is taken to end with: anything.
UNDECLARED = ExitCodes(*[(code, what) for code, what in TABLE if code not in EVERY_COMMAND])
