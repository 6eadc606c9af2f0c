"""A small typed YAML loader for frozen dataclasses (pure Python: PyYAML only).

``from_data(cls, data, source)`` builds ``cls`` from plain YAML data, guided by the
dataclass fields and their type hints. Supported annotations: ``float`` (an int is
accepted, a bool is not; NaN/inf are rejected), ``int``, ``str``, ``bool``,
``Literal[...]``, ``list[T]``, ``tuple[T, ...]``, fixed tuples ``tuple[A, B]``,
``Optional[T]`` / ``T | None`` and nested dataclasses. Unknown keys, missing required
keys (fields without a default) and wrong types raise :class:`FieldError`, a
``ValueError`` whose message names the source and the dotted field path::

    paper.yaml: planner.gamma: must be > 0, got -1.0

All the missing keys of a mapping are reported in one error ("camera: missing required keys:
camera.fx_px, camera.fy_px"; one alone as "camera.fx_px: missing required key").

A dataclass may accept an alternative form of its mapping (e.g. a pose written as a look-at,
a target as a preset): a classmethod ``yaml_form(data)`` returns, for a mapping in that form,
the dataclass that reads it (None: the ordinary form), whose ``resolve()`` returns the
instance it stands for. ``to_data`` writes the ordinary form, which loads to the same value.

A dataclass's ``__post_init__`` may raise ``FieldError`` with a path relative to itself,
or a plain ``ValueError`` "name: problem" naming one of its fields (so that a dataclass of
the numerical core, which knows nothing of this loader, is reported at its field); the
loader prefixes the path of the field being built. ``to_data`` is the inverse:
dataclasses to dicts, tuples to lists, so ``yaml.safe_dump`` can write it back.

The YAML reader also takes ``1e4`` as a float (YAML 1.2 style; PyYAML's YAML 1.1 resolver
would read it as a string). It refuses, with the file named, what a scenario never needs and
a hostile file could use: anything but a regular file (a FIFO, which would block, a device,
a directory), a file larger than :data:`MAX_FILE_BYTES`, a binary (NUL bytes) or
non-UTF-8 file, YAML anchors, aliases and merge keys (no "billion laughs" expansion), nesting
deeper than :data:`MAX_DEPTH` levels, duplicate keys in a mapping (no silent "last one
wins"), and integers of 64 bits or more. Values quoted in messages are cut to about
:data:`SHOW_CHARS` characters (:func:`short`); the file's name is shown with its control
characters escaped (:func:`printable`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import reprlib
import stat
import types
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "FieldError", "format_path", "from_data", "printable",
           "read_yaml", "short", "to_data"]

MAX_FILE_BYTES = 256 * 1024  # a scenario is ~8 KB; PyYAML parses 256 KB in about a second
MAX_DEPTH = 32  # a scenario nests 6 levels (target.parts[i].marks[j].p_TM_m[k])
SHOW_CHARS = 80  # values quoted in error messages are cut to about this many characters
MAX_INT = 2**63  # integers must fit in 64 bits (signed)

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 2, 6, 6, 4
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = SHOW_CHARS - 10


def short(value, limit: int = SHOW_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, without ever formatting a huge value whole."""
    try:
        text = _REPR.repr(value)
    except ValueError:  # an int too long to convert to decimal
        text = f"<an int of {value.bit_length()} bits>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def format_path(path: tuple) -> str:
    """Dotted path of a field: ("a", "b", 2, "c") -> "a.b[2].c"."""
    text = ""
    for part in path:
        if not isinstance(part, int):
            part = printable(part) if len(str(part)) <= SHOW_CHARS else short(str(part))
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


class FieldError(ValueError):
    """Bad value at a field path; ``str()`` gives "source: path: message"."""

    def __init__(self, path: tuple | str, message: str, source: str | None = None):
        self.path = (path,) if isinstance(path, str) else tuple(path)
        self.message = message
        self.source = source
        prefix = f"{printable(source)}: " if source else ""
        where = format_path(self.path)
        super().__init__(f"{prefix}{where}: {message}" if where else f"{prefix}{message}")


class _Loader(yaml.SafeLoader):
    """SafeLoader that also resolves 1e4, -2.5E-3 ... as floats, and refuses anchors,
    aliases, merge keys, nesting deeper than MAX_DEPTH and duplicate keys."""

    _depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            kind = "aliases (*name)" if isinstance(event, yaml.AliasEvent) else "anchors (&name)"
            raise yaml.composer.ComposerError(
                None, None, f"YAML {kind} are not supported in a scenario file", event.start_mark)
        if self._depth >= MAX_DEPTH:
            raise yaml.composer.ComposerError(
                None, None, f"nested deeper than {MAX_DEPTH} levels", event.start_mark)
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise yaml.constructor.ConstructorError(
                        None, None, "YAML merge keys (<<) are not supported in a scenario file",
                        key_node.start_mark)
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:  # unhashable: PyYAML names it below
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {short(key)}", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def read_yaml(path: str | Path, source: str | None = None) -> Any:
    """Parse a YAML file; ValueError naming the file when it is missing, larger than
    MAX_FILE_BYTES, not UTF-8 text, or not YAML this loader accepts (see the module doc)."""
    source = printable(source or str(path))
    limit = f"the {MAX_FILE_BYTES // 1024} KB limit of a scenario file"
    try:
        # O_NONBLOCK: opening a FIFO does not wait for a writer (it is then refused)
        fd = os.open(Path(path), os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
        with open(fd, "rb") as file:
            mode, size = os.fstat(fd).st_mode, os.fstat(fd).st_size
            data = b"" if not stat.S_ISREG(mode) or size > MAX_FILE_BYTES \
                else file.read(MAX_FILE_BYTES + 1)
    except (OSError, ValueError) as error:  # ValueError: a NUL byte in the path
        reason = getattr(error, "strerror", None) or _cut(str(error), 100)
        raise ValueError(f"{source}: cannot read the file ({reason})") from None
    if not stat.S_ISREG(mode):
        raise ValueError(f"{source}: not a regular file ({_file_kind(mode)}): a scenario is "
                         "read from a file only")
    if size > MAX_FILE_BYTES:
        raise ValueError(f"{source}: the file is {_size(size)}, larger than {limit}")
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"{source}: the file is larger than {limit}")
    if b"\0" in data:
        raise ValueError(f"{source}: a binary file, not YAML text (a NUL byte at offset "
                         f"{data.index(0)})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(f"{source}: not UTF-8 text (byte 0x{data[error.start]:02x} at offset "
                         f"{error.start})") from None
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as error:
        raise ValueError(f"{source}: invalid YAML: {_one_line(error)}") from None
    except (ValueError, RecursionError) as error:  # e.g. an int of more than 4300 digits
        raise ValueError(f"{source}: invalid YAML: {_cut(str(error), 200)}") from None


def _file_kind(mode: int) -> str:
    """'a directory', 'a FIFO (named pipe)', ... of a file that is not a regular one."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def printable(text) -> str:
    """``text`` with every character that is not printable (control characters, terminal
    escape sequences, line breaks, bidirectional overrides) written as its Python escape
    (``\\x1b``, ``\\n``, ``\\u202e``): what a message shows of a name or a path."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _cut(text: str, limit: int) -> str:
    """The first line of ``text``, cut to ``limit`` characters."""
    lines = text.strip().splitlines()
    text = lines[0] if lines else ""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _size(size: int) -> str:
    return f"{size / 2**20:.1f} MB ({size} bytes)" if size >= 2**20 else f"{size} bytes"


def _one_line(error: yaml.YAMLError) -> str:
    """'line L, column C: problem' of a parser error (its text spans several lines)."""
    mark = getattr(error, "problem_mark", None)
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    problem = _cut(problem, 200)
    return f"line {mark.line + 1}, column {mark.column + 1}: {problem}" if mark else problem


def _type_name(value) -> str:
    return "null" if value is None else type(value).__name__


def _convert(tp, value, path: tuple):
    origin = get_origin(tp)
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None:
            if type(None) in args:
                return None
            raise FieldError(path, "must not be null")
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _convert(arg, value, path)
            except FieldError as error:
                errors.append(error)
        # A list or mapping was meant for the member of that shape (e.g. an explicit list
        # beside a "auto" Literal): its error is the helpful one.
        shaped = [error for arg, error in zip((a for a in args if a is not type(None)), errors)
                  if get_origin(arg) in (list, tuple) and isinstance(value, list)]
        if len(errors) == 1 or shaped:
            raise (shaped or errors)[0]
        raise FieldError(path, f"no type of {tp} accepts it")
    if origin is Literal:
        if value not in get_args(tp) or isinstance(value, bool):
            choices = ", ".join(repr(a) for a in get_args(tp))
            raise FieldError(path, f"must be one of {choices}, got {short(value)}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise FieldError(path, f"must be a list, got {_type_name(value)}")
        args = get_args(tp)
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise FieldError(path, f"must hold {len(args)} items, got {len(value)}")
            pairs = enumerate(zip(args, value, strict=True))
            return tuple(_convert(a, v, (*path, i)) for i, (a, v) in pairs)
        item = args[0] if args else Any
        items = [_convert(item, v, (*path, i)) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if tp is bool:
        if not isinstance(value, bool):
            raise FieldError(path, f"must be a bool, got {_type_name(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise FieldError(path, f"must be an integer, got {_type_name(value)} {short(value)}")
        if not -MAX_INT <= value < MAX_INT:
            raise FieldError(path, f"must fit in 64 bits, got {short(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FieldError(path, f"must be a number, got {_type_name(value)} {short(value)}")
        try:
            value = float(value)
        except OverflowError:  # an int beyond the float range
            raise FieldError(path, f"must be finite, got {short(value)}") from None
        if not math.isfinite(value):
            raise FieldError(path, f"must be finite, got {value}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise FieldError(path, f"must be a string, got {_type_name(value)}")
        return value
    raise TypeError(f"unsupported annotation {tp!r} at {format_path(path)}")


def _build(cls, data, path: tuple):
    form = getattr(cls, "yaml_form", None)
    if form is not None and isinstance(data, dict):
        try:
            alternative = form(data)
        except FieldError as error:
            raise FieldError(path + error.path, error.message) from None
        if alternative is not None:
            return _resolve(_build(alternative, data, path), path)
    if not isinstance(data, dict):
        got = _type_name(data)
        raise FieldError(path, f"must be a mapping of {cls.__name__} fields, got {got}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            raise FieldError((*path, str(key)), f"unknown key; expected one of {sorted(fields)}")
    missing = [name for name, field in fields.items() if name not in data
               and field.default is dataclasses.MISSING
               and field.default_factory is dataclasses.MISSING]
    if len(missing) == 1:
        raise FieldError((*path, missing[0]), "missing required key")
    if missing:
        names = ", ".join(format_path((*path, name)) for name in missing)
        raise FieldError(path, f"missing required keys: {names}")
    kwargs = {name: _convert(hints[name], data[name], (*path, name))
              for name in fields if name in data}
    try:
        return cls(**kwargs)
    except FieldError as error:
        raise FieldError(path + error.path, error.message) from None
    except ValueError as error:  # "name: problem" (the core's parameter types) names a field
        name, _, problem = str(error).partition(": ")
        if name in fields and problem:
            raise FieldError((*path, name), problem) from None
        raise FieldError(path, str(error)) from None


def _resolve(form, path: tuple):
    """The instance an alternative form (e.g. a look-at pose) stands for, its errors at path."""
    try:
        return form.resolve()
    except FieldError as error:
        raise FieldError(path + error.path, error.message) from None
    except ValueError as error:  # the numerical core's
        raise FieldError(path, str(error)) from None


def from_data(cls: type, data, source: str | None = None):
    """Build dataclass ``cls`` from plain data; FieldError naming source and field path."""
    try:
        return _build(cls, data, ())
    except FieldError as error:
        raise FieldError(error.path, error.message, source) from None


def to_data(obj) -> Any:
    """Plain data (dicts, lists, scalars) of a dataclass tree, the inverse of from_data."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_data(v) for v in obj]
    return obj
