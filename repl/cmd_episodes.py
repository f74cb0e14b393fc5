"""`recall episodes list|show ID|forget ID|export FILE|import FILE|migrate|copy SRC DST`: the episode memory.

  list         every stored episode, one line each: its id, failed operation
               and diagnosis (name/arity), the diagnosis' class in the
               failure taxonomy, its skeleton's length (abstract steps,
               clusters as often as learned), its record -- learned (times
               a demonstration of it was learned), uses (times retrieved
               for a supervised failure), successes (times its plan worked
               on the cell) -- whether it is retired, and when last used
  show ID      the episode as the frame episode_ID (the top level's
               show_frame(episode_ID))
  forget ID    delete the episode
  export FILE  every episode as `.kb` facts (stored_episode/4), for review
               and sharing; FILE '-' is standard output
  import FILE  add the episodes of an export, read as data, never run: a
               directive, a rule, a syntax error, a malformed episode or one
               naming an operator the kb does not have is exit 2 with its
               file:line and the store unchanged; an episode equivalent to a
               stored one is merged (kept once), so importing a store's own
               export changes nothing
  migrate      bring the store to this recall's schema version (its forward
               migrations, in one transaction); says from which version.
               A PostgreSQL store of an older version is written only after
               this; a store of a newer version is refused
  copy SRC DST copy every episode of store SRC, with its record, into store
               DST (made if new), merged as import merges, in one
               transaction; SRC and DST are each a path or a
               postgresql:// URL

The store is --store, else $RECALL_STORE, else the per-user one: a path
(SQLite) or postgresql://user@host:port/db (PostgreSQL; libpq's PGPASSWORD,
PGPASSFILE and sslmode apply; pip install 'recall[fleet]'). A URL is
printed with its password as ***. Learning
merges equivalent episodes and retires one whose plan failed three times in
a row (docs/cli.md says the rules).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from . import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "done"),
    (exitcodes.USAGE, "bad input: an unknown episode id, an export file that cannot be imported (file:line; "
                      "nothing stored), no store to show or export from, a bad store (not a store, a newer "
                      "schema, a server unreachable or refusing the password: nothing changed)"),
)
ACTIONS = ("list", "show", "forget", "export", "import", "migrate", "copy")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("episodes", help="list, show, forget, export and import stored episodes",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    actions = p.add_subparsers(dest="action", metavar="|".join(ACTIONS), required=True)
    helps = {"list": "list the stored episodes and their records", "show": "show one episode as a frame",
             "forget": "delete one episode", "export": "write the episodes as .kb facts",
             "import": "add the episodes of an export file",
             "migrate": "bring the store to this recall's schema version",
             "copy": "copy the episodes of one store into another"}
    for action in ACTIONS:
        a = actions.add_parser(action, help=helps[action], description=helps[action])
        if action in ("show", "forget"):
            a.add_argument("id", metavar="ID", type=int, help="the episode's id (as `list` shows it)")
        if action in ("export", "import"):
            a.add_argument("file", metavar="FILE", help="the export file ('-': standard output, for export)")
        if action == "copy":
            a.add_argument("source", metavar="SRC", help="the store copied from (a path or a postgresql:// URL)")
            a.add_argument("destination", metavar="DST", help="the store copied into (made if new)")
        else:
            options.add_store(a)
        options.add_kb(a)
        options.add_json(a)
        a.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recall.kb.episodes import StoreError
    from recall.lang import RecallError

    name = f"recall episodes {args.action}"
    try:
        return ACTION_RUNS[args.action](args)
    except _Refused as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return exitcodes.USAGE
    except (StoreError, RecallError, OSError, ImportError) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return exitcodes.USAGE


class _Refused(Exception):
    """Bad input this command names itself."""


def _engine(kb: list[str]) -> Any:
    """The engine the episodes are read against: the shipped kb (and the
    user's files) when --kb is given, else the failure taxonomy alone."""
    from recall.kb import load_engine
    if kb:
        from recall.kb.episodes import episode_engine
        return episode_engine(kb)
    return load_engine([], shipped=False, knowledge=["failure_taxonomy.kb"])


def _reading(args: argparse.Namespace, missing_ok: bool) -> Any:
    """The store opened for reading, or None when there is none (and `missing_ok`)."""
    from recall.kb.episodes import EpisodeStore, store_path
    path = store_path(args.store)
    if not path.exists():
        if missing_ok:
            return None
        raise _Refused(f"{path}: no episode store there (nothing has been learned)")
    return EpisodeStore(path, readonly=True)


def _summary(engine: Any, stored: Any) -> dict[str, Any]:
    from recall.kb.episodes import frame_slots, key_texts, utc
    fop, fdg = key_texts(stored)
    values = dict(frame_slots(engine, stored))
    cls = values.get("diagnosis_class")
    return {"id": stored.id, "failed_operation": fop, "diagnosis": fdg,
            "diagnosis_class": cls.name if cls is not None else None,
            "skeleton_length": values["skeleton_length"], "uses": stored.record.retrieved,
            "successes": stored.record.worked, "learned": stored.record.learned,
            "failed_in_row": stored.record.failed_in_row, "last_used": stored.record.last_used,
            "last_used_utc": utc(stored.record.last_used) if stored.record.last_used is not None else None,
            "retired": stored.record.retired is not None, "source": stored.source}


def run_list(args: argparse.Namespace) -> int:
    store = _reading(args, missing_ok=True)
    episodes = [] if store is None else list(store.all())
    if store is not None:
        store.close()
    engine = _engine(args.kb)
    rows = [_summary(engine, e) for e in episodes]
    if args.json:
        print(json.dumps(rows, indent=2))
        return exitcodes.OK
    if not rows:
        print("no stored episodes", file=sys.stderr)
        return exitcodes.OK
    from recall.lang.terms import functor_key
    head = ("id", "failed operation", "diagnosis", "class", "steps", "learned", "uses", "successes", "status",
            "last used")
    table = [head]
    for e, r in zip(episodes, rows):
        table.append((str(r["id"]), "{}/{}".format(*functor_key(e.fop)), "{}/{}".format(*functor_key(e.fdg)),
                      r["diagnosis_class"] or "-", str(r["skeleton_length"]), str(r["learned"]), str(r["uses"]),
                      str(r["successes"]), "retired" if r["retired"] else "active", r["last_used_utc"] or "never"))
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    numeric = {0, 4, 5, 6, 7}
    for row in table:
        print("  ".join(c.rjust(w) if i in numeric else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths)))
              .rstrip())
    return exitcodes.OK


def _one(args: argparse.Namespace) -> Any:
    store = _reading(args, missing_ok=False)
    try:
        stored = store.get(args.id)
    finally:
        store.close()
    if stored is None:
        raise _Refused(f"no episode {args.id} in {store.path}")
    return stored


def run_show(args: argparse.Namespace) -> int:
    stored = _one(args)
    engine = _engine(args.kb)
    if args.json:
        from recall.kb.episodes import episode_from_stored, names_of, skeleton_json
        out = _summary(engine, stored)
        out["skeleton"] = skeleton_json(episode_from_stored(stored.fop, stored.fdg, stored.skeleton, stored.details),
                                        names_of(stored))
        print(json.dumps(out, indent=2))
    else:
        from recall.kb.episodes import frame_text
        print(frame_text(engine, stored))
    return exitcodes.OK


def run_forget(args: argparse.Namespace) -> int:
    from recall.kb.episodes import EpisodeStore, store_path
    path = store_path(args.store)
    if not path.exists():
        raise _Refused(f"no episode {args.id} in {path} (no episode store there)")
    with EpisodeStore(path) as store:
        if not store.forget(args.id):
            raise _Refused(f"no episode {args.id} in {path}")
    if args.json:
        print(json.dumps({"forgotten": args.id, "store": str(path)}))
    else:
        print(f"forgot episode {args.id} of {path}", file=sys.stderr)
    return exitcodes.OK


def run_export(args: argparse.Namespace) -> int:
    from recall.kb.episodes import export_text, write_export
    if args.file == "-" and args.json:
        raise _Refused("--json with FILE '-': the export itself is standard output")
    store = _reading(args, missing_ok=False)
    try:
        episodes = list(store.all())
        origin = str(store.path)
    finally:
        store.close()
    text = export_text(episodes, origin)
    if args.file == "-":
        sys.stdout.write(text)
        return exitcodes.OK
    write_export(args.file, text)
    if args.json:
        print(json.dumps({"file": args.file, "episodes": len(episodes), "store": origin}))
    else:
        print(f"exported {len(episodes)} episode(s) of {origin} to {args.file}", file=sys.stderr)
    return exitcodes.OK


def run_import(args: argparse.Namespace) -> int:
    from recall.kb.episodes import EpisodeStore, episode_engine, read_export, store_path
    from recall.kb.planning import domain_for
    from recall.kb.supervision import supervisor_engine
    path = store_path(args.store)
    # the operators a supervised recovery may use: the maintenance ones too
    domain = domain_for(supervisor_engine(episode_engine(args.kb)))
    episodes = read_export(args.file, domain)      # all checked before the store is opened
    with EpisodeStore(path) as store:
        done = store.import_episodes(episodes)
    new = [eid for eid, how in done if how is None]
    merged = [eid for eid, how in done if how is not None]
    if args.json:
        print(json.dumps({"store": str(path), "imported": [{"id": eid, "merged": how} for eid, how in done]}))
    else:
        print(f"imported {len(done)} episode(s) into {path}: {len(new)} new"
              + (f" ({', '.join(map(str, new))})" if new else "")
              + (f", {len(merged)} merged with stored ones ({', '.join(map(str, merged))})" if merged else ""),
              file=sys.stderr)
    return exitcodes.OK


def run_migrate(args: argparse.Namespace) -> int:
    from recall.kb.episodes import EpisodeStore, is_url, store_path
    path = store_path(args.store)
    if not is_url(path) and not path.exists():
        raise _Refused(f"{path}: no episode store there (nothing to migrate)")
    # a server store is opened as it is, then migrated; a SQLite one is
    # migrated by its writing open (one transaction)
    with EpisodeStore(path, readonly=is_url(path)) as store:
        before, after = store.migrate()
        where = store.location()
    if args.json:
        print(json.dumps({"store": where, "from": before, "to": after, "migrated": before != after}))
    elif before == after:
        print(f"{where}: the episode store is at schema version {after} already; nothing to migrate",
              file=sys.stderr)
    else:
        print(f"{where}: the episode store was migrated from schema version {before} to {after}", file=sys.stderr)
    return exitcodes.OK


def run_copy(args: argparse.Namespace) -> int:
    from recall.kb.episodes import copy_store, is_url, store_path
    source, destination = store_path(args.source), store_path(args.destination)
    if not is_url(source) and not source.exists():
        raise _Refused(f"{source}: no episode store there to copy from")
    report = copy_store(source, destination)
    if args.json:
        print(json.dumps(report.to_json()))
    else:
        print(f"copied {report.read} episode(s) of {report.source} into {report.destination}: {report.new} new, "
              f"{report.merged} merged with stored ones", file=sys.stderr)
    return exitcodes.OK


ACTION_RUNS = {"migrate": run_migrate, "copy": run_copy, "list": run_list, "show": run_show, "forget": run_forget, "export": run_export, "import": run_import}
