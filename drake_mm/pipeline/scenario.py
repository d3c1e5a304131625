"""Scenarios: typed dataclasses loaded from YAML (a misspelt key is an error).

A scenario is everything one run needs: the robot, its initial state, the motion
problem and its reference, the controller's gains and limits, the compensator,
the obstacles, the simulator settings, the duration and the logging period.

:func:`load_scenario` refuses every file that cannot be read or is not a scenario
with one :class:`ScenarioError` naming the file and, where there is one, the field
and the line: a missing file, a directory, a file it may not read, one that is not
UTF-8 text, an empty one, a YAML syntax error, a section or a value of the wrong kind
(null, a list, a number, text), an unknown or repeated key.  The document is checked
against the schema (:class:`drake_mm.schema.Scenario`) node by node before
``pydrake.common.yaml.yaml_load_typed`` builds the dataclasses, so no other exception
comes out.  The values themselves are checked by
:func:`drake_mm.pipeline.validation.check_scenario`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import stat
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_mm.schema import Scenario

__all__ = ["ScenarioError", "load_scenario", "scenario_from_yaml", "read_scenario_text",
           "dump_scenario", "MAX_SCENARIO_BYTES"]

#: Largest scenario file read (bytes; ours).  The paper's files are about 2 kB; a
#: waypoint list of 20000 points fits.
MAX_SCENARIO_BYTES = 1_000_000

_FIELD = re.compile(r"[A-Za-z_]\w*(?:\[\d+\])*(?:\.[A-Za-z_]\w*(?:\[\d+\])*)*")


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the field.

    Parameters
    ----------
    message : what is wrong, starting with the field (``"controller.K = [...]: ..."``).
    field : the dotted field (``controller.K``, ``obstacles[0].position``); by default
        the leading field of ``message``, if it starts with one.
    source : the scenario file, when the error comes from one.
    line, column : 1-based position in ``source``.

    Notes
    -----
    ``str(error)`` is ``"SOURCE, line L, column C: MESSAGE"`` (the parts that are known).
    """

    def __init__(self, message: str, *, field: str | None = None, source=None,
                 line: int | None = None, column: int | None = None):
        super().__init__(message)
        self.message = message
        if field is None:
            m = _FIELD.match(message)
            if m and message[m.end():m.end() + 1] in (" ", ":", ""):
                field = m.group(0)
        self.field = field
        self.source = None if source is None else str(source)
        self.line = line
        self.column = column

    def location(self) -> str:
        """``"SOURCE, line L, column C"`` (the known parts; "" if none)."""
        parts = [self.source] if self.source else []
        if self.line is not None:
            parts.append(f"line {self.line}")
            if self.column is not None:
                parts.append(f"column {self.column}")
        return ", ".join(parts)

    def with_source(self, source) -> ScenarioError:
        """The same error, located in the file ``source``."""
        return ScenarioError(self.message, field=self.field, source=source, line=self.line,
                             column=self.column)

    def __str__(self) -> str:
        where = self.location()
        return f"{where}: {self.message}" if where else self.message

    def __reduce__(self):  # keep the keyword attributes across processes (pickle)
        return (_rebuild_error, (self.message, self.field, self.source, self.line,
                                 self.column))


def _rebuild_error(message, field, source, line, column):
    return ScenarioError(message, field=field, source=source, line=line, column=column)


# ----------------------------------------------------------------------------
# reading the file
# ----------------------------------------------------------------------------
def read_scenario_text(path) -> str:
    """The text of a scenario file; :class:`ScenarioError` naming the file otherwise.

    Refused: a missing path, a directory, anything not a regular file, a file larger
    than :data:`MAX_SCENARIO_BYTES`, one that cannot be read (permission, I/O), one
    that is not UTF-8 text, an empty one (nothing but blanks and comments).
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ScenarioError("no such file", source=path, field="") from None
    except PermissionError:
        raise ScenarioError("permission denied: cannot look at this path (a folder on "
                            "the way is not accessible)", source=path, field="") from None
    except (OSError, ValueError) as err:  # ValueError: a NUL in the path
        raise ScenarioError(f"cannot access the file ({_os_reason(err)})", source=path,
                            field="") from None
    if stat.S_ISDIR(st.st_mode):
        inside = sorted(p.name for p in path.glob("*.yaml"))[:4] if _listable(path) else []
        hint = (f"; it holds {', '.join(inside)}{', ...' if len(inside) == 4 else ''}: "
                "give the file(s)" if inside else "")
        raise ScenarioError(f"is a directory, not a scenario file{hint}", source=path,
                            field="")
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError("is not a regular file (a device, pipe or socket): a scenario "
                            "is a YAML file", source=path, field="")
    if st.st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"is {st.st_size} bytes, larger than a scenario file can be "
                            f"({MAX_SCENARIO_BYTES} bytes): is it the right file?",
                            source=path, field="")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SCENARIO_BYTES + 1)
    except PermissionError:
        raise ScenarioError("permission denied: the file cannot be read", source=path,
                            field="") from None
    except OSError as err:
        raise ScenarioError(f"cannot read the file ({_os_reason(err)})", source=path,
                            field="") from None
    return decode_scenario_bytes(data, source=path)


def decode_scenario_bytes(data: bytes, *, source="<data>") -> str:
    """UTF-8 text of ``data`` (a leading BOM dropped); :class:`ScenarioError` if it is
    not UTF-8, too large or empty."""
    if len(data) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"larger than a scenario file can be ({MAX_SCENARIO_BYTES} "
                            "bytes)", source=source, field="")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        column = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1
        raise ScenarioError(f"not UTF-8 text: byte 0x{data[err.start]:02x} cannot be "
                            "decoded (is it a YAML file?)", source=source, line=line,
                            column=column, field="") from None
    return text


def _listable(path: Path) -> bool:
    try:
        next(iter(path.iterdir()), None)
        return True
    except OSError:
        return False


def _os_reason(err) -> str:
    return getattr(err, "strerror", None) or str(err)


# ----------------------------------------------------------------------------
# the document against the schema
# ----------------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """YAML's safe loader (the one pydrake's loader derives from)."""


_YAML_TAG = "tag:yaml.org,2002:"
#: The YAML tags a scenario may hold (explicit or resolved): plain data only.
_ALLOWED_TAGS = {_YAML_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map")}


def _kind(node, loader) -> str:
    """What a node is, for messages: 'a list', 'a section', 'null', 'the number 3'."""
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    if isinstance(node, yaml.MappingNode):
        return "a section (key: value pairs)"
    value = _scalar(node, loader, "")
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"the truth value {node.value}"
    if isinstance(value, (int, float)):
        return f"the number {_shorten(node.value)}"
    return f"the text {_shorten(repr(str(value)))}"


def _shorten(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[:n] + "..."


def _scalar(node, loader, where):
    try:
        return loader.construct_object(node, deep=True)
    except yaml.YAMLError as err:
        raise _node_error(node, where, f"cannot read this value ({_problem(err)})") from None
    except (ValueError, OverflowError) as err:
        raise _node_error(node, where, f"cannot read this value ({err})") from None


def _node_error(node, where: str, text: str) -> ScenarioError:
    mark = node.start_mark
    message = f"{where}: {text}" if where else text
    return ScenarioError(message, field=where, line=mark.line + 1, column=mark.column + 1)


def _problem(err) -> str:
    return " ".join(str(getattr(err, "problem", None) or err).split())


def _fields(schema) -> dict:
    """name -> type of a dataclass or of a pydrake class with ``__fields__``."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    return {f.name: f.type for f in schema.__fields__}


def _is_record(schema) -> bool:
    return isinstance(schema, type) and (dataclasses.is_dataclass(schema)
                                         or hasattr(schema, "__fields__"))


def _type_text(schema) -> str:
    origin = typing.get_origin(schema)
    if origin is list:
        (item,) = typing.get_args(schema)
        return f"a list of {_type_text(item).removeprefix('a ').removeprefix('an ')}s" \
            if not typing.get_origin(item) else "a list of lists of numbers"
    if _is_record(schema):
        return "a section"
    return {float: "a number", int: "an integer", bool: "true or false",
            str: "a string"}.get(schema, str(schema))


def _check_node(node, schema, where: str, loader, *, root=False) -> None:
    """Check that ``node`` can be loaded as ``schema``; ScenarioError naming the field."""
    if node.tag not in _ALLOWED_TAGS:
        raise _node_error(node, where, f"the YAML tag {node.tag} is not allowed here "
                          f"({_type_text(schema)} is expected)")
    optional = None
    if typing.get_origin(schema) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(schema) if a is not type(None)]
        optional = args[0] if len(args) == 1 else None
        if optional is None:
            return  # not used by the schema; yaml_load_typed reports on it
        if isinstance(node, yaml.ScalarNode) and _scalar(node, loader, where) is None:
            return
        schema = optional
    if _is_record(schema):
        _check_section(node, schema, where, loader, root=root)
    elif typing.get_origin(schema) is dict:
        _check_mapping(node, schema, where, loader)
    elif typing.get_origin(schema) is list:
        if not isinstance(node, yaml.SequenceNode):
            got = _kind(node, loader)
            hint = " (write [] for none)" if got == "nothing (null)" else ""
            raise _node_error(node, where, f"{_type_text(schema)} is expected, got "
                              f"{got}{hint}")
        (item,) = typing.get_args(schema)
        for i, sub in enumerate(node.value):
            _check_node(sub, item, f"{where}[{i}]", loader)
    else:
        _check_scalar(node, schema, where, loader)


def _check_mapping(node, schema, where, loader) -> None:
    """A ``{name: value}`` field (e.g. ``robot.locked_joints``): a mapping of plain names
    to values of the schema's value type, each name once."""
    if not isinstance(node, yaml.MappingNode):
        got = _kind(node, loader)
        hint = " (write {} for none)" if got == "nothing (null)" else ""
        value = _type_text(typing.get_args(schema)[1]).removeprefix("a ")
        raise _node_error(node, where, f"a mapping of names to {value}s is expected "
                          f"(name: value), got {got}{hint}")
    _, item = typing.get_args(schema)
    seen = {}
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode) or not key_node.value:
            raise _node_error(key_node, where, "a key must be a plain name")
        key = key_node.value
        if key in seen:
            raise _node_error(key_node, f"{where}.{key}", f"given twice (lines {seen[key]} "
                              f"and {key_node.start_mark.line + 1}); keep one")
        seen[key] = key_node.start_mark.line + 1
        _check_node(value_node, item, f"{where}.{key}", loader)


def _check_section(node, schema, where, loader, *, root=False) -> None:
    fields = _fields(schema)
    what = "the scenario file" if root else where
    if not isinstance(node, yaml.MappingNode):
        got = _kind(node, loader)
        if got == "nothing (null)":
            text = (f"is empty (null): give its fields ({', '.join(list(fields)[:6])}"
                    f"{', ...' if len(fields) > 6 else ''}) under it, indented, or remove "
                    "the line to keep the defaults")
        else:
            text = f"a section of fields is expected, got {got}"
        if root:
            raise _node_error(node, "", "a scenario is a YAML mapping of its fields (name, "
                              f"duration, robot, reference, ...), got {got}")
        raise _node_error(node, where, text)
    seen = {}
    for key_node, _ in node.value:
        if key_node.tag == _YAML_TAG + "merge":
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            raise _node_error(key_node, where, "a key must be a plain name, got "
                              f"{_kind(key_node, loader)}")
        key = key_node.value
        if key in seen:
            raise _node_error(key_node, _join(where, key), f"given twice (lines {seen[key]} "
                              f"and {key_node.start_mark.line + 1}); keep one")
        seen[key] = key_node.start_mark.line + 1
    try:
        loader.flatten_mapping(node)  # YAML merge keys (<<: *anchor)
    except yaml.YAMLError as err:
        raise _node_error(node, where, f"bad merge key ({_problem(err)})") from None
    for key_node, value_node in node.value:
        key = key_node.value
        if not isinstance(key, str):
            raise _node_error(key_node, where, "a key must be a plain name")
        if root and key.startswith("_"):
            continue  # private root keys (YAML templates) are ignored, as by pydrake
        field = _join(where, key)
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1)
            hint = f" (did you mean {_join(where, close[0])}?)" if close else \
                f" (allowed: {', '.join(fields)})"
            raise _node_error(key_node, field, f"unknown key in {what}{hint}")
        _check_node(value_node, fields[key], field, loader)


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _check_scalar(node, schema, where, loader) -> None:
    expected = _type_text(schema)
    if not isinstance(node, yaml.ScalarNode):
        raise _node_error(node, where, f"{expected} is expected, got {_kind(node, loader)}")
    value = _scalar(node, loader, where)
    ok = False
    if schema is float:
        if isinstance(value, bool) or value is None:
            ok = False
        elif isinstance(value, int):
            ok = _float_or_none(value) is not None
            if not ok:
                raise _node_error(node, where, f"the number {_shorten(node.value)} is "
                                  "too large")
        elif isinstance(value, float):
            ok = True
        elif isinstance(value, str) and node.style is None:
            ok = _float_or_none(value) is not None  # e.g. 1e-7 (YAML 1.1 reads it as text)
    elif schema is int:
        ok = (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and math.isfinite(value) and value.is_integer())
    elif schema is bool:
        ok = isinstance(value, bool)
    elif schema is str:
        ok = isinstance(value, str)
    else:
        ok = True  # a type the schema does not use; yaml_load_typed reports on it
    if not ok:
        raise _node_error(node, where, f"{expected} is expected, got {_kind(node, loader)}")


def _float_or_none(value):
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return None


def _compose(text: str, source):
    """The YAML node tree of ``text``; ScenarioError with line and column otherwise."""
    try:
        loader = _Loader(text)
    except yaml.reader.ReaderError as err:  # a character YAML does not allow
        pos = getattr(err, "position", 0) or 0
        line = text.count("\n", 0, pos) + 1
        column = pos - (text.rfind("\n", 0, pos) + 1) + 1
        raise ScenarioError(f"YAML syntax error: the character "
                            f"#x{getattr(err, 'character', 0) or 0:04x} is not allowed in "
                            "YAML text", source=source, line=line, column=column,
                            field="") from None
    try:
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        context = ""
        if err.context and err.context_mark is not None:
            context = (f" ({err.context} at line {err.context_mark.line + 1}, column "
                       f"{err.context_mark.column + 1})")
        raise ScenarioError(f"YAML syntax error: {_problem(err)}{context}", source=source,
                            line=None if mark is None else mark.line + 1,
                            column=None if mark is None else mark.column + 1,
                            field="") from None
    except yaml.YAMLError as err:
        raise ScenarioError(f"YAML syntax error: {_problem(err)}", source=source,
                            field="") from None
    except RecursionError:
        raise ScenarioError("YAML nesting too deep", source=source, field="") from None
    return loader, node


def scenario_from_yaml(text: str, *, source="<text>", default_name: str = "run") -> Scenario:
    """A :class:`Scenario` from YAML ``text`` (every field not given keeps its default).

    Raises
    ------
    ScenarioError
        Located in ``source`` (and at a line and column where there is one), naming the
        field: YAML syntax, an empty document, a section or value of the wrong kind, an
        unknown or repeated key.
    """
    if len(text) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"larger than a scenario file can be ({MAX_SCENARIO_BYTES} "
                            "bytes)", source=source, field="")
    loader, node = _compose(text, source)
    if node is None:
        raise ScenarioError("the file is empty (no YAML mapping of scenario fields; write "
                            "{} for the default scenario)", source=source, field="")
    try:
        _check_node(node, Scenario, "", loader, root=True)
    except ScenarioError as err:
        raise err.with_source(source) from None
    except RecursionError:
        raise ScenarioError("YAML nesting too deep", source=source, field="") from None
    finally:
        loader.dispose()
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())
    except Exception as err:  # any gap left by the check above: still a ScenarioError
        raise ScenarioError(f"cannot load the scenario: {' '.join(str(err).split())}",
                            source=source, field="") from err
    if scenario.name == "run":
        scenario.name = default_name
    return scenario


def load_scenario(path) -> Scenario:
    """Load a scenario YAML file.

    A scenario named ``run`` (the default) takes the file's stem as its name; a relative
    ``robot.model_url`` is a path from the scenario file's folder.

    Raises
    ------
    ScenarioError
        Naming the file and the field (see :func:`read_scenario_text`,
        :func:`scenario_from_yaml`).
    """
    path = Path(path)
    scenario = scenario_from_yaml(read_scenario_text(path), source=path,
                                  default_name=path.stem)
    resolve_model_path(scenario, path.parent)
    return scenario


def resolve_model_path(scenario: Scenario, folder) -> None:
    """A relative file path in ``robot.model_url`` and ``robot.packages`` made absolute
    against ``folder`` (the scenario file's folder), in place; ``package://`` URLs and
    absolute paths stay."""
    robot = scenario.robot
    robot.packages = {name: (path if not path or Path(path).is_absolute()
                             else str((Path(folder) / path).resolve()))
                      for name, path in robot.packages.items()}
    url = robot.model_url
    if "://" in url or not url or Path(url).is_absolute():
        return
    robot.model_url = str((Path(folder) / url).resolve())


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text, every default filled in."""
    return yaml_dump_typed(scenario)
