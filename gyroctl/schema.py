"""The schema of a configuration section: one declaration per key.

A section of a scenario file is a settings dataclass, and each of its keys is declared
once, as a field of that class: its name, its kind (from the annotation, or given),
its default, its unit and its admissible range with the reason (the field's
:func:`key` metadata), and its doc (the entry of its parameter in the class's numpydoc
docstring). :func:`section_keys` reads the declarations back as :class:`SectionKey`
values; the configuration loader's checks (:func:`check_kind`,
:meth:`Range.check`), the configuration reference, ``gyroctl presets show`` and the
range table (:func:`gyroctl.config.ranges`) are all derived from them.

The core sections (``[plant]``, ``[simulation]``, ...) declare their keys so, and
so may a law's settings; a law may also declare its section as a dict of
:class:`SectionKey` (:attr:`gyroctl.Controller.section`). This module knows nothing
of either: it is the vocabulary both use.

Examples
--------
>>> import dataclasses
>>> @dataclasses.dataclass(frozen=True)
... class Pendulum:
...     '''A pendulum.
...
...     Parameters
...     ----------
...     length : float
...         Length of the rod.
...     '''
...     length: float = key(1.0, unit="m", range=Range(0.0, 10.0, "a lab-sized rod",
...                                                     low_open=True))
>>> k = section_keys(Pendulum)["length"]
>>> k.kind, k.unit, k.default, k.range.text(), k.doc
('number', 'm', 1.0, '0 < v <= 10', 'Length of the rod.')
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import textwrap
import types
import typing
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError, ParameterError

__all__ = ["KINDS", "NO_DEFAULT", "Range", "SectionKey", "bind", "check_kind", "field_kind",
           "is_number", "key", "one_of", "parameter_docs", "section_keys"]

#: The kinds of value a key may take: a number (a TOML integer or float), an integer,
#: a boolean, a string, an array of numbers (nested for matrices) and a gain (a
#: number, a list of diagonal entries or a square matrix).
KINDS = ("number", "integer", "boolean", "string", "array", "gain")

class _NoDefault:
    """The type of :data:`NO_DEFAULT` (one instance, kept by pickling)."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "NO_DEFAULT"

    def __reduce__(self):
        return (_NoDefault, ())


#: The :attr:`SectionKey.default` of a key that every file must give.
NO_DEFAULT = _NoDefault()

#: Where a field's declaration is kept in its ``dataclasses.field`` metadata.
_METADATA = "gyroctl.key"


# The value-level primitives the checks below need (re-exported by gyroctl._checks).

def show(value: object, limit: int = 60) -> str:
    """A short, safe ``repr`` for messages (huge integers, deep or long arrays)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def to_float(field: str, value: object) -> float:
    """``float(value)`` for any real number, or raise naming ``field`` (no OverflowError)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        raise ParameterError(field, f"expected a number, got {type(value).__name__} "
                             f"{show(value)}")
    try:
        return float(value)
    except OverflowError:
        raise ParameterError(field, f"{show(value)} is too large for a floating-point "
                             "number") from None



def one_of(field: str, value: object, choices, *, quoted: bool = False) -> str:
    """``value`` if it is one of the names ``choices``, else raise naming ``field``.

    The one rule and message for a key that names a choice (``"expected one of a, b,
    got 'c'"``): ``quoted`` shows the choices as ``'a', 'b'``.

    Parameters
    ----------
    field : str
        The key or argument, for the message.
    value : object
        The value given (any object: only a ``str`` among ``choices`` passes).
    choices : iterable of str
        The names admitted (a tuple, or a dict's keys), in the order the message lists
        them.
    quoted : bool
        List them quoted (``repr``) rather than bare.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    ParameterError
        For any other value.

    Examples
    --------
    >>> one_of("simulation.engine", "jit", ("fused", "compiled"))
    Traceback (most recent call last):
    ...
    gyroctl.errors.ParameterError: simulation.engine: expected one of fused, compiled, got 'jit'
    """
    if not (isinstance(value, str) and value in choices):
        names = ", ".join(map(repr, choices) if quoted else choices)
        raise ParameterError(field, f"expected one of {names}, got {show(value)}")
    return value


#: Deepest nesting of an array in a configuration (a matrix of [real, imag] pairs).
MAX_DEPTH = 3


def leaves(field: str, value: object):
    """``(field[i][j], number)`` of every leaf of a nested list, without recursion.

    Raises :class:`ParameterError` for arrays nested deeper than :data:`MAX_DEPTH`.
    """
    stack = [(field, value, 0)]
    while stack:
        name, v, depth = stack.pop()
        if isinstance(v, list):
            if depth >= MAX_DEPTH:
                raise ParameterError(field, f"arrays nested deeper than {MAX_DEPTH} levels")
            stack.extend((f"{name}[{i}]", x, depth + 1) for i, x in reversed(list(enumerate(v))))
        else:
            yield name, v


@dataclass(frozen=True)
class Range:
    """The admissible values of a numeric configuration key, and why.

    For an array or gain key the range applies to each entry's magnitude: entries
    are 0 or have ``low <= |v| <= high``. Declared once, with its key (:func:`key`,
    :class:`SectionKey`); the configuration loader checks it and the configuration
    reference shows it.

    Parameters
    ----------
    low, high : float or None
        The bounds (None: unbounded on that side).
    reason : str
        Why values beyond them are refused, quoted in the error message.
    low_open, high_open : bool
        Whether the bound itself is refused (``<`` rather than ``<=``).
    entries : bool
        An array or gain key: the bounds apply to each entry's magnitude.

    Examples
    --------
    >>> r = Range(0.0, 1.0, "a ratio", high_open=True)
    >>> r.text()
    '0 <= v < 1'
    >>> r.check("f", 1.0)
    Traceback (most recent call last):
    ...
    gyroctl.errors.ParameterError: f: 1.0 is outside the admissible range 0 <= v < 1: a ratio
    """

    low: float | None
    high: float | None
    reason: str
    low_open: bool = False
    entries: bool = False  # an array or gain: bounds on each entry's magnitude
    high_open: bool = False

    def text(self) -> str:
        """The range as a formula, e.g. ``0 < v <= 1e+06`` or ``|v| <= 1e+06``.

        Returns
        -------
        str
        """
        v = "|v|" if self.entries else "v"
        lo = "" if self.low is None else f"{self.low:g} {'<' if self.low_open else '<='} "
        hi = "" if self.high is None else f" {'<' if self.high_open else '<='} {self.high:g}"
        text = f"{lo}{v}{hi}"
        return f"v = 0 or {text}" if self.entries and self.low else text

    def check(self, field: str, value: object) -> None:
        """Raise :class:`~gyroctl.errors.ParameterError` naming ``field`` unless
        ``value`` is in range.

        Parameters
        ----------
        field : str
            The key as the user wrote it (``"plant.kxx"``, ``"adaptive.Q[1]"``).
        value : number
            The value (an entry of an array key).

        Raises
        ------
        ParameterError
            For a value outside the range, or NaN, with the reason.
        """
        x = to_float(field, value)
        if math.isnan(x):
            raise ParameterError(field, "NaN is not a value")
        m = abs(x) if self.entries else x
        if self.entries and m == 0.0:
            return
        low_bad = self.low is not None and (m <= self.low if self.low_open else m < self.low)
        high_bad = self.high is not None and (m >= self.high if self.high_open else m > self.high)
        if low_bad or high_bad:
            raise ParameterError(field, f"{show(value)} is outside the admissible range "
                                 f"{self.text()}: {self.reason}")


@dataclass(frozen=True)
class SectionKey:
    """One key of a TOML section: its kind, the settings field it fills, its range,
    unit, default and doc.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`: ``"number"``, ``"integer"``, ``"boolean"``,
        ``"string"``, ``"array"`` (numbers, possibly nested) or ``"gain"`` (a number,
        a list of diagonal entries or a matrix).
    attribute : str, optional
        The settings field, when it differs from the key (``lambda`` is
        ``lambda_``).
    range : Range, optional
        The admissible values and why (:class:`Range`), checked when a file is read
        and shown in the configuration reference.
    unit : str, optional
        The unit of the value (``"kg"``, ``"rad/s"``; ``"1/w0"`` for a
        non-dimensional time); empty for a pure number, a string or a flag.
    default : object, optional
        The value a file that leaves the key out runs with; :data:`NO_DEFAULT` when
        every file must give it. Filled in from the settings field by
        :func:`gyroctl.schema.section_keys`. Like ``doc``, not compared by ``==``.
    doc : str, optional
        What the key means: the description of its parameter in the settings class's
        docstring (filled in by :func:`gyroctl.schema.section_keys`).
    """

    kind: str
    attribute: str | None = None
    range: Range | None = None
    unit: str = ""
    # Read from the settings, not part of what the key is (and an array default
    # would make the key unhashable).
    default: Any = dataclasses.field(default=NO_DEFAULT, compare=False)
    doc: str = dataclasses.field(default="", compare=False)

    def __post_init__(self) -> None:
        one_of("SectionKey.kind", self.kind, KINDS)
        if self.range is not None and not isinstance(self.range, Range):
            raise ParameterError("SectionKey.range", f"expected a gyroctl.schema.Range, got "
                                 f"{type(self.range).__name__}")


def key(default: Any = NO_DEFAULT, *, unit: str = "", range: Range | None = None,
        kind: str | None = None, default_factory: Any = None) -> Any:
    """Declare a settings field as a key of its section, with its unit and range.

    Use it as the field's default (``m: float = key(unit="kg", range=...)``): it is a
    :func:`dataclasses.field` whose metadata holds the declaration. A class with such
    fields has exactly those as keys (:func:`section_keys`); its other fields are
    not keys of the file.

    Parameters
    ----------
    default : object, optional
        The field's default (none: every file must give the key).
    unit : str, optional
        The value's unit (:attr:`SectionKey.unit`).
    range : Range, optional
        The admissible values and why.
    kind : str, optional
        The kind (:data:`KINDS`), when the annotation does not tell it
        (:func:`field_kind`): ``"gain"`` for a gain given as a number, a diagonal or
        a matrix.
    default_factory : callable, optional
        Builds the default (for a mutable or array default), as in
        :func:`dataclasses.field`.

    Returns
    -------
    dataclasses.Field
    """
    metadata = {_METADATA: {"unit": unit, "range": range, "kind": kind}}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    if default is NO_DEFAULT:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _field_default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return NO_DEFAULT


_TYPE_KINDS = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _annotated_type(settings: type, name: str) -> Any:
    """The field's annotated type, ``X`` for ``X | None``; None when unresolvable."""
    try:
        hint = typing.get_type_hints(settings).get(name)
    except Exception:  # unresolvable forward references: the default tells the kind
        return None
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if len(args) == 1 and typing.get_origin(hint) in (typing.Union, types.UnionType):
        hint = args[0]  # X | None
    return typing.get_origin(hint) or hint


def _value_kind(value: Any, annotated: Any) -> str:
    """The kind a default value (and a container annotation) tell."""
    if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[0] == value.shape[1]:
        return "gain"
    if annotated in (list, tuple, np.ndarray) or isinstance(value, (np.ndarray, list, tuple)):
        return "array"
    if isinstance(value, bool):
        return "boolean"
    return "string" if isinstance(value, str) else "number"


def field_kind(settings: type, f: dataclasses.Field) -> str:
    """The TOML kind of a settings field, from its annotation, else from its default.

    The settings are not built for this (a field may have no default). A ``bool``,
    ``int``, ``float`` or ``str`` annotation is its kind (a float field given an
    integer default is a number); otherwise a square matrix default is a gain (a
    number, a diagonal or a matrix), a list, tuple or array an array, and anything
    else a number; ``X | None`` is the kind of ``X``.

    Parameters
    ----------
    settings : type
        The settings dataclass.
    f : dataclasses.Field
        One of its fields.

    Returns
    -------
    str
        One of :data:`KINDS`.
    """
    annotated = _annotated_type(settings, f.name)
    if annotated in _TYPE_KINDS:
        return _TYPE_KINDS[annotated]
    value = _field_default(f)
    return _value_kind(None if value is NO_DEFAULT else value, annotated)


@functools.cache
def parameter_docs(settings: type) -> dict[str, str]:
    """Parameter name -> its description, from the numpydoc docstring of ``settings``.

    The Parameters section wins over Attributes; an entry may document several
    parameters (``dxx, dyy : float``). The description keeps its line breaks,
    dedented, as numpydoc reads it.

    Parameters
    ----------
    settings : type
        A class with a numpydoc docstring (a settings dataclass).

    Returns
    -------
    dict of str to str
    """
    lines = inspect.cleandoc(settings.__doc__ or "").splitlines()
    out: dict[str, str] = {}
    for title in ("Attributes", "Parameters"):  # Parameters win
        out.update(_section_entries(lines, title))
    return out


def _is_rule(line: str) -> bool:
    return bool(line.strip()) and set(line.strip()) == {"-"}


def _section_entries(lines: list[str], title: str) -> dict[str, str]:
    """The entries of one numpydoc section (``title`` underlined with dashes)."""
    start = next((i + 2 for i in range(len(lines) - 1)
                  if lines[i].strip() == title and _is_rule(lines[i + 1])), None)
    if start is None:
        return {}
    entries: list[tuple[list[str], list[str]]] = []
    for i in range(start, len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and _is_rule(lines[i + 1]):
            break  # the next section's title
        if line[:1] not in (" ", ""):  # "name, name : type"
            entries.append(([n.strip() for n in line.split(" : ")[0].split(",")], []))
        elif entries:
            entries[-1][1].append(line)
    return {name: textwrap.dedent("\n".join(body)).strip("\n")
            for names, body in entries for name in names}


def section_keys(settings: type) -> dict[str, SectionKey]:
    """The keys a settings dataclass declares, in field order, with defaults and docs.

    A class whose fields carry :func:`key` declarations has those fields as keys;
    a class without any (a plug-in law's plain dataclass) has every field as a key,
    of the kind :func:`field_kind` reads. A field that is a Python keyword's key
    (``lambda_``) is not renamed here: a law maps such names with
    :attr:`SectionKey.attribute`.

    Parameters
    ----------
    settings : type
        A settings dataclass.

    Returns
    -------
    dict of str to SectionKey

    Raises
    ------
    ParameterError
        If ``settings`` is not a dataclass, or a declaration is not usable.
    """
    if not (isinstance(settings, type) and dataclasses.is_dataclass(settings)):
        raise ParameterError("Settings", f"expected a dataclass, got {show(settings)}")
    fields = dataclasses.fields(settings)
    declared = [f for f in fields if _METADATA in f.metadata]
    docs = parameter_docs(settings)
    out = {}
    for f in declared or fields:
        meta = f.metadata.get(_METADATA, {})
        out[f.name] = SectionKey(meta.get("kind") or field_kind(settings, f),
                                 range=meta.get("range"), unit=meta.get("unit", ""),
                                 default=_field_default(f), doc=docs.get(f.name, ""))
    return out


def bind(keys: dict[str, SectionKey], settings: type) -> dict[str, SectionKey]:
    """``keys`` (a law's declared section) with each key's default and doc filled in
    from the settings dataclass ``settings`` where the declaration leaves them out.

    Parameters
    ----------
    keys : dict of str to SectionKey
        The declared keys.
    settings : type
        The settings dataclass whose fields they fill.

    Returns
    -------
    dict of str to SectionKey

    Raises
    ------
    ParameterError
        For a key declared twice: in ``keys`` and by :func:`key` on its field.
    """
    is_class = dataclasses.is_dataclass(settings)
    fields = {f.name: f for f in dataclasses.fields(settings)} if is_class else {}
    docs = parameter_docs(settings) if fields else {}
    out = {}
    for name, k in keys.items():
        f = fields.get(k.attribute or name)
        if f is not None and _METADATA in f.metadata:
            raise ParameterError(f"{settings.__name__}.{f.name}", f"key {name!r} is declared "
                                 "twice, in the law's section and by gyroctl.schema.key on "
                                 "the settings field; declare it once")
        default = k.default if k.default is not NO_DEFAULT or f is None else _field_default(f)
        doc = k.doc or docs.get(k.attribute or name, "") or docs.get(name, "")
        out[name] = dataclasses.replace(k, default=default, doc=doc)
    return out


def _check_leaves(name: str, value: Any) -> None:
    try:
        for leaf_name, leaf in leaves(name, value):  # iterative: no RecursionError
            if not is_number(leaf):
                raise ConfigError(leaf_name, f"expected numbers in the array, got {show(leaf)}")
    except ParameterError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(exc.field, str(exc).split(": ", 1)[1]) from None


def is_number(value: Any) -> bool:
    """Whether ``value`` is a TOML number (an int or a float, not a bool).

    Parameters
    ----------
    value : object
        A value as read from TOML.

    Returns
    -------
    bool
    """
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_array(value: Any) -> bool:
    return isinstance(value, list)


# kind -> (is the value of the kind, what the message says was expected); arrays and
# gains then have each leaf checked.
_KIND_TESTS = {
    "number": (is_number, "a number"),
    "integer": (_is_integer, "an integer"),
    "boolean": (lambda v: isinstance(v, bool), "true or false"),
    "string": (lambda v: isinstance(v, str), "a string"),
    "array": (_is_array, "an array"),
    "gain": (lambda v: True, ""),
}


def check_kind(name: str, kind: str, value: Any) -> None:
    """Raise :class:`~gyroctl.errors.ConfigError` naming ``name`` unless ``value`` (as
    read from TOML) is of ``kind``.

    Parameters
    ----------
    name : str
        The key, ``"section.key"``.
    kind : str
        One of :data:`KINDS`.
    value : object
        The value as read from the file.

    Raises
    ------
    ConfigError
        ``expected a number, got 'x'`` and the like; for an array or gain, naming the
        first entry that is not a number (``adaptive.Q[1]``).

    Examples
    --------
    >>> check_kind("simulation.n_points", "integer", 2001.0)
    Traceback (most recent call last):
    ...
    gyroctl.errors.ConfigError: simulation.n_points: expected an integer, got 2001.0
    """
    test, expected = _KIND_TESTS[kind]
    if not test(value):
        raise ConfigError(name, f"expected {expected}, got {show(value)}")
    if kind in ("array", "gain"):
        _check_leaves(name, value)
