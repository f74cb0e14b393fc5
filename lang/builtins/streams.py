"""Stream I/O (ISO 8.11-8.14): opening and closing, the current streams,
character, code and byte I/O, reading and writing terms, format/1,2,3.

Every predicate with a stream argument takes a stream term or an alias;
the ones without use the current input or output (lang/streams.py)."""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from .. import arith
from ..clause_text import ClauseScanner
from ..errors import PrologSyntaxError
from ..format import format_text
from ..iso_errors import (
    PrologThrow,
    domain_error,
    existence_error,
    permission_error,
    representation_error,
    type_error,
    uninstantiation_error,
)
from ..streams import STREAM, Stream, StreamTable, table
from ..terms import NIL, TRUE, Atom, PString, Struct, Var, count_variables, deref, mklist, variables_of
from ..textutil import chars, codes, text_of
from ..writer import Writer, write_canonical
from .checks import MAX_CODE, atom_arg, bound, int_arg, proper_list, var_or
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("streams")

END_OF_FILE = Atom("end_of_file")


def _streams(e: Machine) -> StreamTable:
    return table(e)


# ---------------------------------------------------------------------------
# Opening, closing, selecting.

_OPEN_OPTIONS = ("type", "reposition", "alias", "eof_action", "encoding", "bom", "create", "lock",
                 "buffer", "close_on_abort", "newline", "wait", "locale")


@BUILTINS.det("open", 3)
def bi_open(e: Machine, a: tuple) -> bool:
    return _open(e, a[0], a[1], a[2], NIL)


@BUILTINS.det("open", 4)
def bi_open4(e: Machine, a: tuple) -> bool:
    return _open(e, a[0], a[1], a[2], a[3])


def _open(e: Machine, source: Any, mode_t: Any, stream_t: Any, options_t: Any) -> bool:
    source = bound(source)
    mode = atom_arg(mode_t)
    if type(deref(stream_t)) is not Var:
        raise uninstantiation_error(deref(stream_t))
    options = proper_list(options_t)
    if mode.name not in ("read", "write", "append"):
        raise domain_error("io_mode", mode)
    if type(source) is Atom:
        path = source.name
    elif type(source) is PString:
        path = source.value
    else:
        raise domain_error("source_sink", source)
    binary, reposition, eof_action, encoding = False, False, "error", "utf-8"
    aliases: list[Atom] = []
    streams = _streams(e)
    for opt in options:
        opt = bound(opt)
        if type(opt) is not Struct or len(opt.args) != 1 or opt.name not in _OPEN_OPTIONS:
            raise domain_error("stream_option", opt)
        value = bound(opt.args[0])
        name = opt.name
        if name == "type":
            if value not in (Atom("text"), Atom("binary")):
                raise domain_error("stream_option", opt)
            binary = value is Atom("binary")
        elif name == "reposition":
            if value not in (TRUE, Atom("false")):
                raise domain_error("stream_option", opt)
            reposition = value is TRUE
        elif name == "alias":
            if type(value) is not Atom:
                raise domain_error("stream_option", opt)
            if streams.find(value) is not None:
                raise permission_error("open", "source_sink", Struct("alias", (value,)))
            aliases.append(value)
        elif name == "eof_action":
            if type(value) is not Atom or value.name not in ("error", "eof_code", "reset"):
                raise domain_error("stream_option", opt)
            eof_action = value.name
        elif name == "encoding":
            if type(value) is not Atom:
                raise domain_error("stream_option", opt)
            encoding = _ENCODINGS.get(value.name, value.name)
    stream = streams.open(path, source, mode.name, binary, eof_action, reposition, encoding)
    for alias in aliases:
        streams.set_alias(stream, alias.name)
    return e.unify(stream_t, stream.term)


_ENCODINGS = {"utf8": "utf-8", "text": "utf-8", "octet": "latin-1", "iso_latin_1": "latin-1",
              "ascii": "ascii", "unicode_be": "utf-16-be", "unicode_le": "utf-16-le"}


@BUILTINS.det("close", 1)
def bi_close(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    streams.close(streams.get(a[0]))
    return True


@BUILTINS.det("close", 2)
def bi_close2(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    stream = streams.get(a[0])
    for opt in proper_list(a[1]):
        opt = bound(opt)
        if not (type(opt) is Struct and opt.name == "force" and len(opt.args) == 1
                and deref(opt.args[0]) in (TRUE, Atom("false"))):
            raise domain_error("close_option", opt)
    streams.close(stream)
    return True


def _stream_or_var(t: Any) -> Any:
    """The argument of current_input/current_output: unbound or a stream term."""
    t = deref(t)
    if type(t) is Var:
        return t
    if type(t) is Struct and t.name == STREAM and len(t.args) == 1:
        return t
    raise domain_error("stream", t)


@BUILTINS.det("current_input", 1)
def bi_current_input(e: Machine, a: tuple) -> bool:
    return e.unify(_stream_or_var(a[0]), _streams(e).current_input.term)


@BUILTINS.det("current_output", 1)
def bi_current_output(e: Machine, a: tuple) -> bool:
    return e.unify(_stream_or_var(a[0]), _streams(e).current_output.term)


@BUILTINS.det("set_input", 1)
def bi_set_input(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    streams.current_input = streams.input(a[0], binary=streams.get(a[0]).binary)
    return True


@BUILTINS.det("set_output", 1)
def bi_set_output(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    streams.current_output = streams.output(a[0], binary=streams.get(a[0]).binary)
    return True


@BUILTINS.det("set_stream", 2)
def bi_set_stream(e: Machine, a: tuple) -> bool:
    """SWI-Prolog's set_stream/2 for the properties that mean something here."""
    streams = _streams(e)
    stream = streams.get(a[0])
    prop = bound(a[1])
    if type(prop) is Struct and len(prop.args) == 1:
        value = bound(prop.args[0])
        if prop.name == "alias" and type(value) is Atom:
            streams.set_alias(stream, value.name)
            return True
        if prop.name == "eof_action" and type(value) is Atom and value.name in ("error", "eof_code", "reset"):
            stream.eof_action = value.name
            return True
        if prop.name in ("type", "encoding", "buffer", "buffer_size", "close_on_abort", "tty",
                         "line_position", "newline", "representation_errors", "record_position"):
            return True
    raise domain_error("stream_property", prop)


def _properties(stream: Stream) -> list[Any]:
    props: list[Any] = []
    if stream.path is not None:
        props.append(Struct("file_name", (Atom(stream.path),)))
    props.append(Struct("mode", (Atom(stream.mode),)))
    props.append(Atom("input" if stream.input else "output"))
    props.extend(Struct("alias", (Atom(x),)) for x in stream.aliases)
    props.append(Struct("position", (_position(stream),)))
    if stream.input:
        end = "past" if stream.past_end else ("at" if stream.source_done and stream.at >= len(stream.buf)
                                               else "not")
        props.append(Struct("end_of_stream", (Atom(end),)))
        props.append(Struct("eof_action", (Atom(stream.eof_action),)))
    props.append(Struct("reposition", (Atom("true" if stream.reposition else "false"),)))
    props.append(Struct("type", (Atom("binary" if stream.binary else "text"),)))
    props.append(Struct("line_count", (stream.lines + 1,)))
    return props


def _position(stream: Stream) -> Any:
    return Struct("$stream_position", (stream.chars, stream.lines + 1, stream.linepos, stream.chars))


_PROPERTY_NAMES = ("file_name", "mode", "input", "output", "alias", "position", "end_of_stream",
                   "eof_action", "reposition", "type", "line_count")


@BUILTINS.nondet("stream_property", 2)
def bi_stream_property(e: Machine, a: tuple) -> Iterator[bool]:
    streams = _streams(e)
    s = deref(a[0])
    if type(s) is Var:
        candidates = streams.all_open()
    elif type(s) is Struct and s.name == STREAM and len(s.args) == 1:
        found = streams.find(s)
        candidates = [found] if found is not None else []
        if found is None:
            raise existence_error("stream", s)
    else:
        raise domain_error("stream", s)
    prop = deref(a[1])
    if type(prop) is not Var and not (type(prop) is Atom and prop.name in _PROPERTY_NAMES or
                                      type(prop) is Struct and prop.name in _PROPERTY_NAMES):
        raise domain_error("stream_property", prop)
    for stream in candidates:
        for p in _properties(stream):
            mark = len(e.trail)
            if e.unify(s, stream.term) and e.unify(prop, p):
                yield True
            e.undo_to(mark)


@BUILTINS.det("set_stream_position", 2)
def bi_set_stream_position(e: Machine, a: tuple) -> bool:
    stream = _streams(e).get(a[0])
    pos = bound(a[1])
    if not (type(pos) is Struct and pos.name == "$stream_position" and len(pos.args) == 4):
        raise domain_error("stream_position", pos)
    if not stream.reposition or stream.file is None:
        raise permission_error("reposition", "stream", deref(a[0]))
    offset = deref(pos.args[0])
    if stream.input and not stream.binary:
        stream.file.seek(0)
        stream.buf, stream.at, stream.source_done, stream.past_end = "", 0, False, False
        stream.chars = stream.lines = stream.linepos = 0
        while stream.chars < offset and stream.peek() is not None:
            stream.take()
        return True
    stream.file.seek(offset)
    stream.chars = offset
    return True


@BUILTINS.det("at_end_of_stream", 0)
def bi_at_end_of_stream(e: Machine, a: tuple) -> bool:
    return _at_end(_streams(e).current_input)


@BUILTINS.det("at_end_of_stream", 1)
def bi_at_end_of_stream1(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    stream = streams.get(a[0])
    if not stream.input:
        raise permission_error("input", "stream", deref(a[0]))
    return _at_end(stream)


def _at_end(stream: Stream) -> bool:
    if stream.past_end:
        return True
    return stream.at_end()


@BUILTINS.det("flush_output", 0)
def bi_flush_output(e: Machine, a: tuple) -> bool:
    _streams(e).current_output.flush()
    return True


@BUILTINS.det("flush_output", 1)
def bi_flush_output1(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    stream = streams.get(a[0])
    if stream.input:
        raise permission_error("output", "stream", deref(a[0]))
    stream.flush()
    return True


@BUILTINS.det("line_count", 2)
def bi_line_count(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], _streams(e).get(a[0]).lines + 1)


@BUILTINS.det("line_position", 2)
def bi_line_position(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], _streams(e).get(a[0]).linepos)


@BUILTINS.det("character_count", 2)
def bi_character_count(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], _streams(e).get(a[0]).chars)


# ---------------------------------------------------------------------------
# Characters, codes and bytes.

def _out(e: Machine, a: tuple, n: int, binary: bool = False) -> Stream:
    """The output stream of a call with `n` arguments besides the stream."""
    streams = _streams(e)
    if len(a) == n:
        s = streams.current_output
        if s.binary != binary:
            raise permission_error("output", "binary_stream" if s.binary else "text_stream", s.term)
        return s
    return streams.output(a[0], binary)


def _in(e: Machine, a: tuple, n: int, binary: bool = False) -> Stream:
    streams = _streams(e)
    if len(a) == n:
        s = streams.current_input
        if s.binary != binary:
            raise permission_error("input", "binary_stream" if s.binary else "text_stream", s.term)
        return s
    return streams.input(a[0], binary)


@BUILTINS.det("nl", 0)
def bi_nl(e: Machine, a: tuple) -> bool:
    _out(e, a, 0).write("\n")
    return True


@BUILTINS.det("nl", 1)
def bi_nl1(e: Machine, a: tuple) -> bool:
    _out(e, a, 0).write("\n")
    return True


def _put_char(e: Machine, a: tuple) -> bool:
    stream = _out(e, a, 1)
    c = bound(a[-1])
    if type(c) is not Atom or len(c.name) != 1:
        raise type_error("character", c)
    stream.write(c.name)
    return True


@BUILTINS.det("put_char", 1)
def bi_put_char(e: Machine, a: tuple) -> bool:
    return _put_char(e, a)


@BUILTINS.det("put_char", 2)
def bi_put_char2(e: Machine, a: tuple) -> bool:
    return _put_char(e, a)


def _put_code(e: Machine, a: tuple) -> bool:
    stream = _out(e, a, 1)
    c = int_arg(a[-1])
    if not 0 <= c <= MAX_CODE:
        raise representation_error("character_code")
    stream.write(chr(c))
    return True


@BUILTINS.det("put_code", 1)
def bi_put_code(e: Machine, a: tuple) -> bool:
    return _put_code(e, a)


@BUILTINS.det("put_code", 2)
def bi_put_code2(e: Machine, a: tuple) -> bool:
    return _put_code(e, a)


def _put_byte(e: Machine, a: tuple) -> bool:
    stream = _out(e, a, 1, binary=True)
    b = bound(a[-1])
    if type(b) is not int or not 0 <= b <= 255:
        raise type_error("byte", b)
    stream.write_bytes(bytes([b]))
    return True


@BUILTINS.det("put_byte", 1)
def bi_put_byte(e: Machine, a: tuple) -> bool:
    return _put_byte(e, a)


@BUILTINS.det("put_byte", 2)
def bi_put_byte2(e: Machine, a: tuple) -> bool:
    return _put_byte(e, a)


@BUILTINS.det("tab", 1)
def bi_tab(e: Machine, a: tuple) -> bool:
    return _tab(e, a)


@BUILTINS.det("tab", 2)
def bi_tab2(e: Machine, a: tuple) -> bool:
    return _tab(e, a)


def _tab(e: Machine, a: tuple) -> bool:
    stream = _out(e, a, 1)
    n = arith.evaluate(a[-1])
    if type(n) is not int:
        raise type_error("integer", n)
    stream.write(" " * max(0, min(n, 1 << 24)))
    return True


def _check_in_char(t: Any) -> Any:
    """get_char's argument: unbound, a one-char atom or end_of_file."""
    t = deref(t)
    if type(t) is Var or t is END_OF_FILE or (type(t) is Atom and len(t.name) == 1):
        return t
    raise type_error("in_character", t)


def _check_in_code(t: Any) -> Any:
    t = var_or(t, "integer", (int,))
    if type(t) is int and t != -1 and not 0 <= t <= MAX_CODE:
        raise representation_error("in_character_code")
    return t


def _check_in_byte(t: Any) -> Any:
    t = deref(t)
    if type(t) is Var or (type(t) is int and -1 <= t <= 255):
        return t
    raise type_error("in_byte", t)


def _next(stream: Stream, consume: bool) -> Any:
    """The next character or byte of `stream` (consumed when `consume`),
    None at the end of the stream -- applying its eof_action."""
    stream.check_not_past()
    c = stream.peek()
    if c is None:
        if consume:
            stream.reached_end()
        return None
    if consume:
        stream.take()
    return c


def _get_char(e: Machine, a: tuple, consume: bool) -> bool:
    stream = _in(e, a, 1)
    target = _check_in_char(a[-1])
    c = _next(stream, consume)
    return e.unify(target, END_OF_FILE if c is None else Atom(c))


def _get_code(e: Machine, a: tuple, consume: bool) -> bool:
    stream = _in(e, a, 1)
    target = _check_in_code(a[-1])
    c = _next(stream, consume)
    return e.unify(target, -1 if c is None else ord(c))


def _get_byte(e: Machine, a: tuple, consume: bool) -> bool:
    stream = _in(e, a, 1, binary=True)
    target = _check_in_byte(a[-1])
    b = _next(stream, consume)
    return e.unify(target, -1 if b is None else b)


@BUILTINS.det("get_char", 1)
def bi_get_char(e: Machine, a: tuple) -> bool:
    return _get_char(e, a, True)


@BUILTINS.det("get_char", 2)
def bi_get_char2(e: Machine, a: tuple) -> bool:
    return _get_char(e, a, True)


@BUILTINS.det("peek_char", 1)
def bi_peek_char(e: Machine, a: tuple) -> bool:
    return _get_char(e, a, False)


@BUILTINS.det("peek_char", 2)
def bi_peek_char2(e: Machine, a: tuple) -> bool:
    return _get_char(e, a, False)


@BUILTINS.det("get_code", 1)
def bi_get_code(e: Machine, a: tuple) -> bool:
    return _get_code(e, a, True)


@BUILTINS.det("get_code", 2)
def bi_get_code2(e: Machine, a: tuple) -> bool:
    return _get_code(e, a, True)


@BUILTINS.det("peek_code", 1)
def bi_peek_code(e: Machine, a: tuple) -> bool:
    return _get_code(e, a, False)


@BUILTINS.det("peek_code", 2)
def bi_peek_code2(e: Machine, a: tuple) -> bool:
    return _get_code(e, a, False)


@BUILTINS.det("get_byte", 1)
def bi_get_byte(e: Machine, a: tuple) -> bool:
    return _get_byte(e, a, True)


@BUILTINS.det("get_byte", 2)
def bi_get_byte2(e: Machine, a: tuple) -> bool:
    return _get_byte(e, a, True)


@BUILTINS.det("peek_byte", 1)
def bi_peek_byte(e: Machine, a: tuple) -> bool:
    return _get_byte(e, a, False)


@BUILTINS.det("peek_byte", 2)
def bi_peek_byte2(e: Machine, a: tuple) -> bool:
    return _get_byte(e, a, False)


# ---------------------------------------------------------------------------
# Writing terms.

def _write(e: Machine, a: tuple, quoted: bool, newline: bool = False) -> bool:
    stream = _out(e, a, 1)
    stream.write(Writer(quoted, e.ops, numbervars=True).text(a[-1]) + ("\n" if newline else ""))
    return True


@BUILTINS.det("write", 1)
def bi_write(e: Machine, a: tuple) -> bool:
    return _write(e, a, False)


@BUILTINS.det("write", 2)
def bi_write2(e: Machine, a: tuple) -> bool:
    return _write(e, a, False)


@BUILTINS.det("writeq", 1)
def bi_writeq(e: Machine, a: tuple) -> bool:
    return _write(e, a, True)


@BUILTINS.det("writeq", 2)
def bi_writeq2(e: Machine, a: tuple) -> bool:
    return _write(e, a, True)


@BUILTINS.det("print", 1)
def bi_print(e: Machine, a: tuple) -> bool:
    return _write(e, a, True)


@BUILTINS.det("print", 2)
def bi_print2(e: Machine, a: tuple) -> bool:
    return _write(e, a, True)


@BUILTINS.det("writeln", 1)
def bi_writeln(e: Machine, a: tuple) -> bool:
    return _write(e, a, False, True)


@BUILTINS.det("writeln", 2)
def bi_writeln2(e: Machine, a: tuple) -> bool:
    return _write(e, a, False, True)


@BUILTINS.det("write_canonical", 1)
def bi_write_canonical(e: Machine, a: tuple) -> bool:
    _out(e, a, 1).write(write_canonical(a[-1]))
    return True


@BUILTINS.det("write_canonical", 2)
def bi_write_canonical2(e: Machine, a: tuple) -> bool:
    _out(e, a, 1).write(write_canonical(a[-1]))
    return True


_BOOLEAN_WRITE_OPTIONS = ("quoted", "ignore_ops", "numbervars", "portray", "fullstop", "nl",
                          "cycles", "attributes", "dotlists", "brace_terms", "no_lists", "character_escapes")


def _write_options(t: Any) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    for o in proper_list(t):
        o = bound(o)
        if type(o) is not Struct or len(o.args) != 1:
            raise domain_error("write_option", o)
        value = bound(o.args[0])
        name = o.name
        if name in _BOOLEAN_WRITE_OPTIONS:
            if value not in (TRUE, Atom("false")):
                raise domain_error("write_option", o)
            opts[name] = value is TRUE
        elif name == "max_depth":
            if type(value) is not int:
                raise domain_error("write_option", o)
            opts[name] = value
        elif name == "variable_names":
            names: dict[int, str] = {}
            for pair in proper_list(value):
                pair = bound(pair)
                if not (type(pair) is Struct and pair.name == "=" and len(pair.args) == 2):
                    raise domain_error("write_option", o)
                n, v = bound(pair.args[0]), deref(pair.args[1])
                if type(n) is not Atom:
                    raise domain_error("write_option", o)
                if type(v) is Var and id(v) not in names:
                    names[id(v)] = n.name
            opts[name] = names
        elif name == "spacing":
            if type(value) is not Atom or value.name not in ("standard", "next_argument"):
                raise domain_error("write_option", o)
            opts[name] = value.name == "next_argument"
        elif name in ("priority", "portray_goal", "module", "blobs", "partial", "quote_non_ascii"):
            continue
        else:
            raise domain_error("write_option", o)
    return opts


def _write_term(e: Machine, a: tuple) -> bool:
    stream = _out(e, a, 2)
    opts = _write_options(a[-1])
    w = Writer(opts.get("quoted", False), e.ops, ignore_ops=opts.get("ignore_ops", False),
               var_names=opts.get("variable_names"), max_depth=opts.get("max_depth", 0),
               spacing=opts.get("spacing", False), numbervars=opts.get("numbervars", False))
    text = w.text(a[-2])
    if opts.get("fullstop"):
        text += "."
    if opts.get("nl"):
        text += "\n"
    stream.write(text)
    return True


@BUILTINS.det("write_term", 2)
def bi_write_term(e: Machine, a: tuple) -> bool:
    return _write_term(e, a)


@BUILTINS.det("write_term", 3)
def bi_write_term3(e: Machine, a: tuple) -> bool:
    return _write_term(e, a)


# ---------------------------------------------------------------------------
# format/1,2,3 and with_output_to/2.

_SINKS = {"atom": Atom, "string": PString, "codes": codes, "chars": chars}


def _format(e: Machine, stream: Stream, fmt: Any, args: Any) -> None:
    stream.write(format_text(e, _format_text(fmt), args, column=stream.linepos))


def _format_text(fmt: Any) -> str:
    fmt = bound(fmt)
    if type(fmt) is Struct and not (fmt.name == "." and len(fmt.args) == 2):
        raise type_error("text", fmt)
    return text_of(fmt, "text")


@BUILTINS.det("format", 1)
def bi_format(e: Machine, a: tuple) -> bool:
    _format(e, _out(e, a, 1), a[0], NIL)
    return True


@BUILTINS.det("format", 2)
def bi_format2(e: Machine, a: tuple) -> bool:
    _format(e, _out(e, a, 2), a[0], a[1])
    return True


@BUILTINS.det("format", 3)
def bi_format3(e: Machine, a: tuple) -> bool:
    sink = bound(a[0])
    if type(sink) is Struct and sink.name in _SINKS and len(sink.args) == 1:
        text = format_text(e, _format_text(a[1]), a[2])
        return e.unify(sink.args[0], _SINKS[sink.name](text))
    _format(e, _streams(e).output(sink), a[1], a[2])
    return True


@BUILTINS.det("sformat", 3)
def bi_sformat(e: Machine, a: tuple) -> bool:
    return e.unify(a[0], PString(format_text(e, _format_text(a[1]), a[2])))


@BUILTINS.det("with_output_to", 2)
def bi_with_output_to(e: Machine, a: tuple) -> bool:
    sink = bound(a[0])
    if not (type(sink) is Struct and sink.name in _SINKS and len(sink.args) == 1):
        raise domain_error("output_sink", sink)
    streams = _streams(e)
    buf = streams.open_memory()
    old_stream, old_out = streams.current_output, e.out
    streams.current_output = buf
    e.out = buf.file        # code that writes to engine.out directly is captured too
    try:
        ok = e.once(a[1])
        text = buf.file.getvalue()
    finally:
        streams.current_output, e.out = old_stream, old_out
        streams.close(buf)
    return ok and e.unify(sink.args[0], _SINKS[sink.name](text))


# ---------------------------------------------------------------------------
# Reading terms.

_READ_OPTIONS = ("variables", "variable_names", "singletons", "syntax_errors", "double_quotes",
                 "term_position", "subterm_positions", "comments", "module", "backquoted_string",
                 "character_escapes", "cycles", "dotlists", "var_prefix")


def _read_options(t: Any) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    for o in proper_list(t):
        o = bound(o)
        if type(o) is not Struct or len(o.args) != 1 or o.name not in _READ_OPTIONS:
            raise domain_error("read_option", o)
        if o.name == "syntax_errors":
            v = bound(o.args[0])
            if type(v) is not Atom or v.name not in ("error", "fail", "quiet", "dec10"):
                raise domain_error("read_option", o)
        elif o.name == "double_quotes":
            v = bound(o.args[0])
            if type(v) is not Atom or v.name not in ("codes", "chars", "atom", "string"):
                raise domain_error("read_option", o)
        opts[o.name] = o.args[0]
    return opts


def read_clause(e: Machine, stream: Stream, flags: dict[str, Any] | None = None) -> tuple[Any, dict[str, Var]]:
    """The next clause of `stream` and its variable names; (end_of_file, {})
    at the end. The stream is left just after the clause's end `.`, also
    when the clause has a syntax error (raised as syntax_error/1)."""
    stream.check_not_past()
    scanner = ClauseScanner(stream.at)
    while True:
        end = scanner.scan(stream.buf, stream.source_done)
        if end is not None:
            break
        if stream.source_done:
            text = stream.buf[stream.at:]
            stream.take(len(text))
            if not scanner.seen_token:
                stream.reached_end()
                return END_OF_FILE, {}
            raise _syntax_error(stream, "end_of_file", stream.lines + 1, stream.linepos)
        start = stream.at
        stream.fill()
        scanner.pos -= start - stream.at      # the buffer may have been shifted
    line, col = stream.lines + 1, stream.linepos
    text = stream.buf[stream.at:end]
    stream.take(end - stream.at)
    from ..reader import Clause, read_items
    try:
        items = read_items(text, stream.label, e.ops, flags if flags is not None else e.flags)
    except PrologSyntaxError as exc:
        where_line = line + exc.line - 1
        raise _syntax_error(stream, exc.message, where_line,
                            exc.column if exc.line > 1 else col + exc.column) from None
    clauses = [i for i in items if isinstance(i, Clause)]
    if len(clauses) != 1:
        raise _syntax_error(stream, "not a clause", line, col)
    return clauses[0].term, clauses[0].varnames


def _syntax_error(stream: Stream, message: str, line: int, col: int) -> PrologThrow:
    where = PString(f"{stream.label}:{line}:{col}")
    return PrologThrow(Struct("error", (Struct("syntax_error", (Atom(message),)),
                                        Struct("context", (Var(), where)))))


def _read_term(e: Machine, a: tuple, stream: Stream, term_t: Any, options_t: Any) -> bool:
    opts = _read_options(options_t)
    flags = e.flags
    if "double_quotes" in opts:
        flags = dict(e.flags, double_quotes=deref(opts["double_quotes"]).name)
    try:
        term, names = read_clause(e, stream, flags)
    except PrologThrow:
        mode = deref(opts.get("syntax_errors", Atom("error")))
        if mode.name in ("fail", "quiet"):
            return False
        raise
    if not e.unify(term_t, term):
        return False
    if "variable_names" in opts:
        pairs = [Struct("=", (Atom(n), v)) for n, v in names.items()]
        if not e.unify(opts["variable_names"], mklist(pairs)):
            return False
    if "variables" in opts and not e.unify(opts["variables"], mklist(variables_of(term))):
        return False
    if "singletons" in opts:
        counts = count_variables(term)
        singles = [Struct("=", (Atom(n), v)) for n, v in names.items() if counts.get(id(v), 0) == 1]
        if not e.unify(opts["singletons"], mklist(singles)):
            return False
    return True


@BUILTINS.det("read_term", 2)
def bi_read_term(e: Machine, a: tuple) -> bool:
    return _read_term(e, a, _in(e, a, 2), a[0], a[1])


@BUILTINS.det("read_term", 3)
def bi_read_term3(e: Machine, a: tuple) -> bool:
    return _read_term(e, a, _in(e, a, 2), a[1], a[2])


@BUILTINS.det("read", 1)
def bi_read(e: Machine, a: tuple) -> bool:
    return _read_term(e, a, _in(e, a, 1), a[0], NIL)


@BUILTINS.det("read", 2)
def bi_read2(e: Machine, a: tuple) -> bool:
    return _read_term(e, a, _in(e, a, 1), a[1], NIL)


@BUILTINS.det("read_term_from_atom", 3)
def bi_read_term_from_atom(e: Machine, a: tuple) -> bool:
    streams = _streams(e)
    stream = streams.open_memory(text_of(bound(a[0])) + " .")
    try:
        return _read_term(e, a, stream, a[1], a[2])
    finally:
        streams.close(stream)

