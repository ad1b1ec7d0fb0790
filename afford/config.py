"""Typed config models, YAML loading and one-line validation errors.

Every config file in ``configs/`` mirrors one of the models here (or a model of a later stage
that derives from :class:`StrictModel`), and every key is commented in the YAML file.

Loading (:func:`load_yaml`) has ``yaml.safe_load`` semantics — :class:`ConfigLoader` is a
``yaml.SafeLoader`` with SafeLoader's constructors only, so no arbitrary objects — and is
bounded: a file is at most :data:`MAX_BYTES` (1 MiB), mappings and lists nest at most
:data:`MAX_DEPTH` (50) levels, aliases expand to at most :data:`MAX_NODES` nodes, and a key
given twice in one mapping is an error naming both lines. Each problem is one line naming the
file, the key, the value and what is allowed.

Every numeric key of a config model has a finite range (``Field(ge=, le=, allow_inf_nan=False)``)
that keeps a run finite and meaningful; a boolean is not accepted where a number is expected.
A range error reads ``w.yaml: key 'physics.dt': expected a number in [0.0001, 0.1], got 1e-09``.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import annotated_types as at
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from afford.errors import ConfigError

M = TypeVar("M", bound=BaseModel)

#: Largest config file read, bytes (the shipped configs are < 10 KiB).
MAX_BYTES = 1 << 20
#: Deepest nesting of mappings / lists (the shipped configs nest 5 levels).
MAX_DEPTH = 50
#: Most YAML nodes a document may expand to through aliases (billion-laughs guard).
MAX_NODES = 1_000_000


# ---------------------------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------------------------
_NUMERIC: dict[type, frozenset[str]] = {}


def _is_of(annotation: Any, kinds: tuple[type, ...]) -> bool:
    """Whether ``annotation`` is one of ``kinds`` or an optional / annotated one of them."""
    if annotation in kinds:
        return True
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _is_of(typing.get_args(annotation)[0], kinds)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return len(args) == 1 and _is_of(args[0], kinds)
    return False


def _is_number_type(annotation: Any) -> bool:
    """``int``, ``float`` or an optional one (``int | None``); not ``bool | float``."""
    return _is_of(annotation, (int, float))


def _is_bool_type(annotation: Any) -> bool:
    """``bool`` or an optional one (``bool | None``): only true / false (or null) are valid."""
    return _is_of(annotation, (bool,))


_BOOLEAN: dict[type, frozenset[str]] = {}


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors, values are validated on assignment,
    a boolean is not a number (``count: true`` is an error, not 1), and a boolean key takes only
    YAML's true / false (pydantic's strict booleans: ``enabled: "false"``, ``grow: no`` quoted
    or ``prune_rules: 0`` are errors, not false)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_numbers(cls, v: Any, info: ValidationInfo) -> Any:
        if isinstance(v, bool):
            if info.field_name in _fields_of(cls, _NUMERIC, _is_number_type):
                raise PydanticCustomError("number_bool", "expected a number, got a boolean")
        elif v is not None and info.field_name in _fields_of(cls, _BOOLEAN, _is_bool_type):
            raise PydanticCustomError("bool_strict", "expected true or false")
        return v


def _fields_of(cls: type[BaseModel], memo: dict[type, frozenset[str]],
               kind: Any) -> frozenset[str]:
    """The names of ``cls``'s fields whose annotation ``kind`` accepts (memoised per class)."""
    names = memo.get(cls)
    if names is None:
        names = memo[cls] = frozenset(n for n, f in cls.model_fields.items()
                                      if kind(f.annotation))
    return names


# ---------------------------------------------------------------------------------------------
# One-line validation messages
# ---------------------------------------------------------------------------------------------
#: pydantic error types that mean "this key needs a number in its range".
_NUMBER_ERRORS = frozenset({
    "greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number",
    "float_parsing", "float_type", "int_parsing", "int_type", "int_from_float",
    "int_parsing_size", "number_bool",
})
_KEY_MSG = re.compile(r"^key '([^']*)': (.*)$", re.DOTALL)


def _unwrap(annotation: Any) -> Any:
    """The model / container type behind ``Annotated[...]`` and ``X | None``."""
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(args) != 1:
                return annotation
            annotation = args[0]
        else:
            return annotation


def _field_at(model: type[BaseModel] | None,
              loc: tuple[Any, ...]) -> tuple[FieldInfo | None, list[str]]:
    """The field an error location points to, and the location without union-member tags."""
    info: FieldInfo | None = None
    typ: Any = model
    key: list[str] = []
    for part in loc:
        typ = _unwrap(typ)
        origin = typing.get_origin(typ)
        if isinstance(part, int) and origin in (list, tuple):
            args = typing.get_args(typ)
            typ, info = (args[0] if args else Any), None
        elif isinstance(typ, type) and issubclass(typ, BaseModel) and part in typ.model_fields:
            info = typ.model_fields[part]
            typ = info.annotation
        elif origin is dict:
            args = typing.get_args(typ)
            typ, info = (args[1] if len(args) == 2 else Any), None
        elif info is not None and isinstance(part, str) and not isinstance(typ, type):
            continue  # a member tag of a union ('float' in 'start_holding.float')
        else:
            typ, info = Any, None
        key.append(str(part))
    return info, key


def _fmt_num(v: Any) -> str:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v) if isinstance(v, float) else str(v)


def _range(info: FieldInfo | None) -> str | None:
    """The allowed interval of a numeric field, e.g. ``[0.0001, 0.1]`` or ``(0, 1]``."""
    if info is None:
        return None
    lo = hi = None
    lo_open = hi_open = False
    for m in info.metadata:
        if isinstance(m, at.Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, at.Ge):
            lo, lo_open = m.ge, False
        elif isinstance(m, at.Lt):
            hi, hi_open = m.lt, True
        elif isinstance(m, at.Le):
            hi, hi_open = m.le, False
    if lo is None and hi is None:
        return None
    left = "(-inf" if lo is None else ("(" if lo_open else "[") + _fmt_num(lo)
    right = "inf)" if hi is None else _fmt_num(hi) + (")" if hi_open else "]")
    return f"{left}, {right}"


def _is_int_field(info: FieldInfo | None, typ: str) -> bool:
    if typ.startswith("int_"):
        return True
    return info is not None and _unwrap(info.annotation) is int


def describe_value(v: Any) -> str:
    """A config value as it reads in a one-line message (short, no newlines)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list | tuple):
        return "a list"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        try:
            float(v.strip())
            is_num = bool(v.strip()) and "_" not in v
        except ValueError:
            is_num = False
        s = v if is_num else repr(v)
    else:
        s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _describe(err: dict[str, Any], model: type[BaseModel] | None = None) -> str:
    info, parts = _field_at(model, tuple(err["loc"]))
    key = ".".join(parts) or "<top level>"
    typ = err["type"]
    if typ == "extra_forbidden":
        return f"unknown key '{key}'"
    if typ == "missing":
        return f"missing key '{key}'"
    got = err.get("input")
    if typ in _NUMBER_ERRORS:
        what = "an integer" if _is_int_field(info, typ) else "a number"
        interval = _range(info)
        if interval is not None:
            return f"key '{key}': expected {what} in {interval}, got {describe_value(got)}"
        what = "an integer" if what == "an integer" else "a finite number"
        return f"key '{key}': expected {what}, got {describe_value(got)}"
    if typ in ("model_type", "model_attributes_type", "dict_type"):
        return f"key '{key}': expected a mapping of keys, got {describe_value(got)}"
    if typ in ("list_type", "tuple_type"):
        return f"key '{key}': expected a list, got {describe_value(got)}"
    if typ == "bool_strict":  # a quoted 'false' is a string: say so
        shown = f"the string {got!r}" if isinstance(got, str) else describe_value(got)
        if isinstance(got, str) and len(shown) > 70:
            shown = shown[:67] + "..."
        return f"key '{key}': expected true or false (unquoted), got {shown}"
    msg = err["msg"]
    if typ == "value_error":
        inner = msg.removeprefix("Value error, ")
        m = _KEY_MSG.match(inner)
        if m:  # a cross-key check naming its own key(s), relative to this location
            sub = ".".join(p for p in (".".join(parts), m.group(1)) if p)
            return f"key '{sub}': {' '.join(m.group(2).split())}"
    got_s = describe_value(got)
    text = f"key '{key}': {msg[0].lower() + msg[1:]}, got {got_s}"
    return " ".join(text.split())


def validate(model: type[M], data: Any, source: str) -> M:
    """Validate ``data`` against ``model``; raise a one-line :class:`ConfigError` naming source and key."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of keys at the top level, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as e:
        errs = e.errors()
        first = _describe(errs[0], model)
        more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
        raise ConfigError(f"{source}: {first}{more}") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply (more than {MAX_DEPTH} levels)") from None


def key_error(key: str, message: str) -> ValueError:
    """A cross-key check's error, raised in a model validator: the message names ``key``
    relative to the model (e.g. ``key_error('size_max', 'expected >= size_min (300), got 200')``),
    and :func:`validate` prefixes the model's own location."""
    return ValueError(f"key '{key}': {message}")


# ---------------------------------------------------------------------------------------------
# YAML
# ---------------------------------------------------------------------------------------------
class _LoadLimit(yaml.YAMLError):
    """A bounded-loading problem (duplicate key, depth, alias expansion) at a line."""

    def __init__(self, problem: str, mark: Any, note: str = "") -> None:
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark
        self.note = note


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_expansion(root: yaml.Node) -> None:
    """Raise unless ``root`` expands (through aliases) to at most MAX_NODES nodes, acyclically."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            on_path.discard(nid)
            size = 1 + sum(sizes[id(c)] for c in _children(node))
            if size > MAX_NODES:
                raise _LoadLimit(f"expands to more than {MAX_NODES} values through aliases",
                                 node.start_mark)
            sizes[nid] = size
            continue
        if nid in sizes:
            continue
        if nid in on_path:
            raise _LoadLimit("an alias refers to the node that contains it (recursive data)",
                             node.start_mark)
        on_path.add(nid)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in sizes)


class ConfigLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` (SafeLoader's constructors only: plain data, no objects) that also
    rejects a key given twice in one mapping, nesting deeper than :data:`MAX_DEPTH` and alias
    expansion beyond :data:`MAX_NODES` nodes."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LoadLimit(f"nested deeper than {MAX_DEPTH} levels",
                                 self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_document(self, node: Any) -> Any:
        _check_expansion(node)
        return super().construct_document(node)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" \
                        or not isinstance(key_node, yaml.ScalarNode):
                    continue  # merge keys may be overridden; complex keys: the base class decides
                key = self.construct_object(key_node)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue
                line = key_node.start_mark.line + 1
                if first is not None:
                    raise _LoadLimit(f"duplicate key {describe_value(key)}", key_node.start_mark,
                                     f" (first given at line {first})")
                seen[key] = line
        return super().construct_mapping(node, deep)


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text with :class:`ConfigLoader`; one-line :class:`ConfigError` naming source."""
    try:
        return yaml.load(text, Loader=ConfigLoader)  # noqa: S506 - a SafeLoader subclass
    except _LoadLimit as e:
        line = e.problem_mark.line + 1
        raise ConfigError(f"{source}: {e.problem} at line {line}{e.note}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        problem = " ".join(str(problem).split())
        raise ConfigError(f"{source}: not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply (more than {MAX_DEPTH} levels)") from None


def load_yaml(path: Path | str) -> Any:
    """Read a YAML config file (at most :data:`MAX_BYTES`, UTF-8) with :func:`parse_yaml`; an
    empty file (no document, or only comments) is an error, not a run on all defaults."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: config file not found")
    if path.is_dir():
        raise ConfigError(f"{path}: expected a YAML file, got a directory")
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the file ({e.strerror or e})") from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_BYTES // (1 << 20)} MiB; expected a config "
                          f"file of at most {MAX_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text (UTF-8) YAML file") from None
    data = parse_yaml(text, str(path))
    if data is None:  # an empty file (or only comments) would run on every default unseen
        raise ConfigError(f"{path}: empty (no keys); expected a mapping of keys (a shipped "
                          f"config to start from: afford config list)")
    return data


def load_config(model: type[M], path: Path | str) -> M:
    """Load a YAML file with :func:`load_yaml` and validate it against ``model``."""
    return validate(model, load_yaml(path), str(path))


def dump_config(cfg: BaseModel) -> dict[str, Any]:
    """The resolved config as plain data (for ``config.yaml`` in run folders and MCAP metadata)."""
    return cfg.model_dump(mode="json")
