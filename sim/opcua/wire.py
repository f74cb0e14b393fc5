"""What crosses the wire: elementary ops and readings as JSON text, and the
checks every answer passes before the supervisor sees it.

Network data is data: it is parsed with `json` (NaN and Infinity refused) and
its shape checked here, field by field; nothing is evaluated. Floats go out
as Python's `repr` (what `json` writes), which reads back to the same float,
so a reading over the wire is the reading in-process, bit for bit, and the
diagnosis made from it is the same. (`Reading.to_json` rounds: it is for
people, not for this.)

An op is a JSON array: the name, then its arguments; an argument that is
itself a term (a move target such as mate(cranfield,sp1)) is an array too:
    ["move_above", ["mate", "cranfield", "sp1"]]
"""
from __future__ import annotations

import json
import math
from typing import Any

from ..protocol import UnknownOperation, normalize_op
from ..readings import N_SAMPLES, Reading

N_CHANNELS = 6
MAX_TEXT = 4 << 20          # characters: no reading, sensor read or snapshot is near this
READING_KEYS = ("op", "completed", "sim_time", "duration", "ft", "presence", "note")


class WireError(ValueError):
    """An answer that is not what the protocol says (says what is wrong)."""


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


# made once (json.dumps and json.loads with an option build one per call)
_ENCODER = json.JSONEncoder(allow_nan=False)
_DECODER = json.JSONDecoder(parse_constant=_refuse_constant)


def loads(text: Any, what: str) -> Any:
    """Strict JSON of a text that came over the wire (WireError otherwise)."""
    if not isinstance(text, str):
        raise WireError(f"{what} is a {type(text).__name__}, not a JSON string")
    if len(text) > MAX_TEXT:
        raise WireError(f"{what} is {len(text)} characters long (at most {MAX_TEXT})")
    try:
        return _DECODER.decode(text)
    except (ValueError, RecursionError) as e:
        raise WireError(f"{what} is not valid JSON: {str(e)[:200]}") from None


def _plain_op(op: tuple) -> list[Any]:
    return [_plain_op(a) if isinstance(a, tuple) else a for a in op]


def encode_op(op: Any) -> str:
    """An elementary op (any form `normalize_op` takes) as its JSON text;
    UnknownOperation for one that is malformed or not plain data."""
    t = normalize_op(op)
    try:
        return _ENCODER.encode(_plain_op(t))
    except (TypeError, ValueError) as e:
        raise UnknownOperation(f"not an elementary operation: {op!r} ({e})") from None


def _as_op(value: Any) -> tuple:
    return tuple(_as_op(a) if isinstance(a, list) else a for a in value)


def decode_op(text: Any) -> tuple:
    """The op a client sent (UnknownOperation when it is no op)."""
    try:
        value = loads(text, "the op")
    except WireError as e:
        raise UnknownOperation(str(e)) from None
    if not isinstance(value, list) or not value or not isinstance(value[0], str):
        raise UnknownOperation(f"not an elementary operation: {text!r} (expected [name, arg, ...])")
    return normalize_op(_as_op(value))


def encode_reading(r: Reading) -> str:
    return _ENCODER.encode({"op": _plain_op(r.op), "completed": r.completed, "sim_time": r.sim_time,
                            "duration": r.duration, "ft": [list(s) for s in r.ft], "presence": r.presence,
                            "note": r.note})


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise WireError(f"{what} is {value!r}, not a finite number")
    return value


def _samples(ft: Any) -> tuple[tuple[float, ...], ...]:
    """The F/T trace, checked: 15 samples of 6 finite numbers. (All floats,
    as a cell sends them, are checked at once; anything else value by value,
    to name the bad one.)"""
    if not isinstance(ft, list) or len(ft) != N_SAMPLES or \
            not all(isinstance(s, list) and len(s) == N_CHANNELS for s in ft):
        raise WireError(f"the reading's ft is not {N_SAMPLES} samples of {N_CHANNELS} numbers")
    flat = [v for s in ft for v in s]
    if not (all(type(v) is float for v in flat) and all(map(math.isfinite, flat))):
        for v in flat:
            _number(v, "an ft value")
    return tuple(map(tuple, ft))


def check_presence(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise WireError(f"{what} is a {type(value).__name__}, not an object")
    mates = value.get("mates")
    if not isinstance(mates, dict) or not all(isinstance(v, bool) for v in mates.values()):
        raise WireError(f"{what} has no mates object of component -> true/false")
    return value


def decode_reading(text: Any, sent: tuple) -> Reading:
    """The Reading of an Execute answer, checked (WireError otherwise)."""
    value = loads(text, "the reading")
    if not isinstance(value, dict):
        raise WireError(f"the reading is a {type(value).__name__}, not an object")
    missing = [k for k in READING_KEYS if k not in value]
    if missing:
        raise WireError(f"the reading has no {', '.join(missing)}")
    op = value["op"]
    if not isinstance(op, list) or not op or op[0] != sent[0]:
        raise WireError(f"the reading is of op {op!r}, not of {sent[0]!r}")
    if not isinstance(value["completed"], bool):
        raise WireError(f"the reading's completed is {value['completed']!r}, not true/false")
    if not isinstance(value["note"], str):
        raise WireError(f"the reading's note is {value['note']!r}, not a string")
    sim_time = _number(value["sim_time"], "the reading's sim_time")
    duration = _number(value["duration"], "the reading's duration")
    samples = _samples(value["ft"])
    presence = check_presence(value["presence"], "the reading's presence")
    return Reading(_as_op(op), value["completed"], sim_time, duration, samples, presence, value["note"])


def encode_sensors(clock: float, presence: dict[str, Any], assembled: list[str]) -> str:
    return _ENCODER.encode({"clock": clock, "presence": presence, "assembled": assembled})


def decode_sensors(text: Any) -> tuple[float, dict[str, Any], list[str]]:
    """(clock, presence, assembled) of a Sensors answer, checked."""
    value = loads(text, "the sensor read")
    if not isinstance(value, dict) or set(value) != {"clock", "presence", "assembled"}:
        raise WireError("the sensor read is not an object of clock, presence and assembled")
    assembled = value["assembled"]
    if not isinstance(assembled, list) or not all(isinstance(c, str) for c in assembled):
        raise WireError(f"the sensor read's assembled is {assembled!r}, not a list of strings")
    return _number(value["clock"], "the clock"), check_presence(value["presence"], "presence"), assembled


def decode_fault_log(text: Any) -> list[tuple[int, str]]:
    value = loads(text, "the fault log")
    if not isinstance(value, list) or not all(
            isinstance(e, list) and len(e) == 2 and type(e[0]) is int and isinstance(e[1], str) for e in value):
        raise WireError("the fault log is not a list of [task index, fault spec]")
    return [(i, s) for i, s in value]
