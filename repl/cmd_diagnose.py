"""`recall diagnose`: learn and score the failure diagnosis model on the cell.

  train  learns the nominal force/torque envelope from nominal runs over many
         seeds, runs a labelled fault-injection campaign on the simulated cell
         and induces the decision tree; writes both as kb files: --out (the
         model; required, so that no default replaces the shipped
         kb/diagnosis_model.kb) and --envelope (default beside --out as
         NAME_envelope.kb). Both are written as a pair: the two texts to
         temporary files beside their targets, then both renamed over them;
         a failure removes the temporary files and changes nothing (exit 2).
  eval   runs a fresh held-out campaign (seeds and fault placements disjoint
         from training) and prints the confusion matrix, the localization
         accuracy and the time per diagnosis; then each diagnosis's state
         update (delete and add lists) learned from the presence sensors at
         its failures, beside diagnoses.kb's, and whether they agree
         ("within": what the sensors tell, the hand-written lists say too).
         --json adds state_updates: per class, failures, learned and
         handwritten ({delete, add}, lifted over the failed operation's
         arguments Op1, Op2, ...; null when not the same on every failure),
         consistent, agrees, confirms, unexplained.
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

from recall.repl import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "done: the model and envelope written (train), the scores printed (eval)"),
    (exitcodes.USAGE, "bad input: a model file that does not parse or names unknown diagnoses, an "
                      "unwritable output or one that could not be written (nothing changed), no --out, "
                      "an unknown problem; or the memory budget reached (--memory)"),
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("diagnose", help="train or evaluate the failure diagnosis model on the cell",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="action", metavar="train|eval", required=True)
    t = sub.add_parser("train", help="learn the envelope and the diagnosis tree from a campaign",
                       description="Learn the envelope and the diagnosis tree from the runs of --problem; "
                                   "--json prints {model, envelope, examples, envelope_keys, nodes, classes}.")
    t.add_argument("--examples", type=int, default=600, help="labelled failures to induce from (default 600)")
    t.add_argument("--nominal", type=int, default=50, help="nominal runs for the envelope (default 50)")
    options.add_seed(t, 1)
    t.add_argument("--out", metavar="FILE.kb", required=True,
                   help="model file to write (required; to regenerate the shipped model, name "
                        "kb/diagnosis_model.kb and kb/diagnosis_envelope.kb yourself)")
    t.add_argument("--envelope", metavar="FILE.kb",
                   help="envelope file to write (default: beside --out as NAME_envelope.kb)")
    options.add_problem(t)
    options.add_kb(t)
    options.add_memory(t)
    options.add_json(t)
    t.set_defaults(func=run)
    e = sub.add_parser("eval", help="score the model on a fresh held-out campaign",
                       description="Score the model on a fresh held-out campaign of --problem's faults (a "
                                   "product the model was not trained on tests how far it carries); --json "
                                   "prints {examples, accuracy, localization, unknown, ms_per_diagnosis, "
                                   "ms_max, classes, confusion}.")
    e.add_argument("--examples", type=int, default=200, help="held-out failures (default 200)")
    options.add_seed(e, 2)
    options.add_model(e)
    e.add_argument("--envelope", metavar="FILE.kb", help="envelope file (default: the shipped one)")
    options.add_problem(e)
    options.add_kb(e)
    options.add_memory(e)
    options.add_json(e)
    e.set_defaults(func=run)


def cell_campaign(envelope: str | None = None, problem: str | None = None, kb_files: list[str] = ()):
    """A Campaign of a problem on the simulated cell (the shipped kb, then
    `kb_files`), with a Monitor on the given envelope."""
    from recall.kb import load_engine
    from recall.kb.diagnosis import ENVELOPE_FILE, Campaign, Envelope, Monitor
    from recall.sim.cell import Cell
    from recall.sim.layout import CellLayout

    holder: dict[str, CellLayout] = {}
    engine = load_engine(list(kb_files)) if kb_files else None
    campaign = Campaign(lambda faults, seed: Cell(holder["layout"], faults, seed=seed), engine=engine,
                        problem=problem)
    holder["layout"] = CellLayout.from_facts(campaign.layout)
    path = Path(envelope) if envelope else ENVELOPE_FILE
    if path.exists():
        from recall.kb.diagnosis import load_envelope
        env = load_envelope(campaign.engine, path)
    else:
        env = Envelope({})
    return campaign, Monitor(campaign.engine, env)


class UsageError(Exception):
    pass


def run(args: argparse.Namespace) -> int:
    from recall.kb.diagnosis import DiagnosisError, MonitorError
    from recall.lang import RecallError
    if not options.apply_memory(args):
        return exitcodes.USAGE
    try:
        return train(args) if args.action == "train" else evaluate(args)
    except (UsageError, DiagnosisError, MonitorError, RecallError, MemoryError) as e:
        print(f"recall diagnose: {options.error_text(e)}", file=sys.stderr)
        return exitcodes.USAGE


def _progress(args: argparse.Namespace, label: str):
    from recall.repl.progress import status, wanted
    return status(label, lambda i: f"{i.get('runs', i.get('examples'))}/{i['of']} {i.get('fault', '')}",
                  enabled=wanted(args.json, getattr(args, "quiet", False)))


def train(args: argparse.Namespace) -> int:
    from recall.kb.diagnosis import Envelope, Features, Monitor, envelope_kb, induce

    from .output_paths import writable

    if args.examples < 10 or args.nominal < 1:
        raise UsageError("--examples must be at least 10 and --nominal at least 1")
    out = Path(args.out)
    # the model takes its envelope with it (never the shipped one by default)
    env_out = Path(args.envelope) if args.envelope else out.with_name(out.stem + "_envelope.kb")
    if out.absolute() == env_out.absolute():
        raise UsageError(f"--out and --envelope name the same file {out}")
    writable(out, "the model file")
    writable(env_out, "the envelope file")
    command = (f"recall diagnose train --examples {args.examples} --nominal {args.nominal} "
               f"--seed {args.seed}" + (f" --problem {shlex.quote(args.problem)}" if args.problem else ""))
    campaign, _ = cell_campaign(None, args.problem, args.kb)
    with _progress(args, "nominal runs") as p:
        bands = campaign.learn_envelope(args.nominal, args.seed, progress=p)
    env_text = envelope_kb(bands, command)
    monitor = Monitor(campaign.engine, Envelope({k: (tuple(v[0]), tuple(v[1])) for k, v in bands.items()}))
    with _progress(args, "training campaign") as p:
        examples = campaign.examples(args.examples, args.seed, "train", monitor, progress=p)
    model = induce(Features(campaign.engine), examples, args.seed,
                   {"command": command, "seed": args.seed})
    try:
        write_pair([(env_out, env_text), (out, model.to_kb())])
    except PairWriteError as e:
        raise UsageError(str(e)) from None
    summary = {"model": str(out), "envelope": str(env_out), "examples": len(examples),
               "envelope_keys": len(bands), "nodes": len(model.nodes), "classes": model.classes}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"learned the envelope ({len(bands)} keys) from {args.nominal} nominal runs -> {env_out}")
        print(f"induced a tree of {len(model.nodes)} nodes over {len(model.classes)} classes "
              f"from {len(examples)} failures -> {out}")
    return exitcodes.OK


class PairWriteError(Exception):
    """A file of the pair could not be written: `target` and why."""

    def __init__(self, target: Path, exc: OSError, replaced: list[Path]) -> None:
        self.target, self.replaced = target, replaced
        said = "; nothing was written" if not replaced else \
            f"; already replaced: {', '.join(map(str, replaced))}"
        super().__init__(f"cannot write {target}: {exc.strerror or exc}{said}")


def write_pair(files: list[tuple[Path, str]]) -> None:
    """Write the texts so that the files change together or not at all:
    each to a temporary file beside its target (flushed to disk), then each
    renamed over its target. A failure before the renames (a full disk, an
    unwritable directory) removes the temporary files and leaves every
    target as it was; a rename replaces a file whole, never half of one."""
    import os
    import tempfile
    temps: list[tuple[str, Path]] = []
    replaced: list[Path] = []
    try:
        for target, text in files:
            try:
                fd, temp = tempfile.mkstemp(dir=target.parent if str(target.parent) else ".",
                                            prefix=f".{target.name}.", suffix=".tmp")
                temps.append((temp, target))
                try:
                    view = memoryview(text.encode("utf-8"))
                    while view:
                        view = view[os.write(fd, view):]
                    os.fchmod(fd, _mode_for(target))
                    os.fsync(fd)
                finally:
                    os.close(fd)
            except OSError as e:
                raise PairWriteError(target, e, replaced) from None
        for temp, target in temps:
            try:
                os.replace(temp, target)
            except OSError as e:
                raise PairWriteError(target, e, replaced) from None
            replaced.append(target)
    finally:
        for temp, target in temps:
            if target not in replaced:
                try:
                    os.unlink(temp)
                except OSError:
                    pass


def _mode_for(target: Path) -> int:
    """The target's permission bits when it exists, else what the umask gives a new file."""
    import os
    try:
        return target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def evaluate(args: argparse.Namespace) -> int:
    from recall.kb.diagnosis import Diagnoser, learn_updates, load_model
    from recall.kb.diagnosis import evaluate as score

    if args.examples < 1:
        raise UsageError("--examples must be at least 1")
    campaign, monitor = cell_campaign(args.envelope, args.problem, args.kb)
    model = load_model(args.model) if args.model else None
    diagnoser = Diagnoser(campaign.engine, model, monitor)
    with _progress(args, "held-out campaign") as p:
        examples = campaign.examples(args.examples, args.seed, "heldout", monitor, progress=p)
    s = score(diagnoser, examples).to_json()
    s["state_updates"] = [u.to_json() for u in learn_updates(monitor, examples)]
    if args.json:
        print(json.dumps(s))
        return exitcodes.OK
    print_scores(s)
    print_updates(s["state_updates"])
    return exitcodes.OK


def print_updates(updates: list[dict[str, Any]]) -> None:
    """The learned state updates beside the hand-written ones (diagnoses.kb)."""
    from rich.markup import escape
    from rich.table import Table

    from .progress import stdout_console

    def lists(u: dict[str, list[str]] | None) -> str:
        if u is None:
            return "(not the same on every failure)"
        return escape(f"del [{', '.join(u['delete'])}] add [{', '.join(u['add'])}]")

    t = Table(title="state updates: learned from the sensors at the failures, beside diagnoses.kb's")
    for col in ("class", "failures", "learned", "hand-written", "agree"):
        t.add_column(col)
    for u in updates:
        verdict = "yes" if u["agrees"] else "within" if u["confirms"] else "no"
        t.add_row(u["class"], str(u["failures"]), lists(u["learned"]), lists(u["handwritten"]), verdict)
    stdout_console().print(t)


def print_scores(s: dict[str, Any]) -> None:
    from rich.table import Table

    from .progress import stdout_console

    t = Table(title=f"diagnosis on {s['examples']} held-out failures (rows: truth, columns: diagnosis)")
    t.add_column("truth")
    for k in range(1, len(s["classes"]) + 1):
        t.add_column(str(k), justify="right")
    for k, (name, row) in enumerate(zip(s["classes"], s["confusion"]), 1):
        t.add_row(f"{k} {name}", *(str(v) if v else "." for v in row))
    c = stdout_console()
    c.print(t)
    c.print(f"accuracy {100 * s['accuracy']:.1f} %, localization {100 * s['localization']:.1f} %, "
            f"unknown {s['unknown']}, {s['ms_per_diagnosis']:.2f} ms per diagnosis (max {s['ms_max']:.2f})")
