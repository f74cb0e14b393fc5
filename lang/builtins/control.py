"""Halting, limits, statistics and messages: the system predicates around
a running query (ISO 8.17.4, 8.17.5 and SWI-Prolog's statistics/2)."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ..errors import Halt
from ..iso_errors import domain_error, indicator, permission_error
from ..terms import Atom, deref, mklist, to_list
from .checks import atom_arg, int_arg, pred_key
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("control")


@BUILTINS.det("halt", 0)
def bi_halt(e: Machine, a: tuple) -> bool:
    raise Halt(0)


@BUILTINS.det("halt", 1)
def bi_halt1(e: Machine, a: tuple) -> bool:
    # the process status is the low byte, as the OS keeps it (SWI-Prolog's
    # halt(-1) exits with 255): every caller then returns a valid exit code
    raise Halt(int_arg(a[0]) & 0xFF)


@BUILTINS.det("statistics", 2)
def bi_statistics(e: Machine, a: tuple) -> bool:
    what = atom_arg(a[0]).name
    ms = int(time.process_time() * 1000)
    values = {"runtime": mklist([ms, 0]), "cputime": time.process_time(),
              "process_cputime": time.process_time(), "inferences": e.inferences,
              "walltime": mklist([int(time.time() * 1000), 0]),
              "real_time": mklist([int(time.time()), 0])}
    if what not in values:
        raise domain_error("statistics_key", deref(a[0]))
    return e.unify(a[1], values[what])


@BUILTINS.det("get_time", 1)
def bi_get_time(e: Machine, a: tuple) -> bool:
    return e.unify(a[0], time.time())


@BUILTINS.det("garbage_collect", 0)
def bi_garbage_collect(e: Machine, a: tuple) -> bool:
    return True


@BUILTINS.det("set_inference_limit", 1)
def bi_set_inference_limit(e: Machine, a: tuple) -> bool:
    n = int_arg(a[0])
    if n < 0:
        raise domain_error("not_less_than_zero", n)
    e.inference_limit = n
    return True


@BUILTINS.det("$print_message", 2)
def bi_print_message(e: Machine, a: tuple) -> bool:
    kind = deref(a[0])
    if type(kind) is Atom and kind.name in ("silent", "informational"):
        return True
    from ..errors_text import describe
    label = {"error": "ERROR: ", "warning": "Warning: "}.get(getattr(kind, "name", ""), "")
    e.warn(label + describe(a[1]).replace("Unhandled exception: Unknown message: ", ""))
    return True


@BUILTINS.det("declare_fluent", 1)
def bi_declare_fluent(e: Machine, a: tuple) -> bool:
    """declare_fluent(Name/Arity) or a list: calls are answered from the
    engine's state overlay (Machine.state), not the database."""
    specs = to_list(a[0])
    for spec in (specs if specs is not None else [a[0]]):
        name, arity = pred_key(spec)
        p = e.preds.get((name, arity))
        if p is not None and p.clauses:
            raise permission_error("modify", "static_procedure", indicator(name, arity))
        e.declare_fluent(name, arity)
    return True

