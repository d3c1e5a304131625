"""Sweep files: what a sweep varies, as typed dataclasses loaded from YAML.

A sweep file is a YAML document of :class:`SweepSpec`, loaded with pydrake's
``yaml_load_typed`` (a misspelt key is an error), like a scenario file::

    description: "initial parameter error x compensator mode x initial pose"
    base: trajectory_tracking       # a packaged experiment, or a path from this file
    set:                            # changes made to every run
      - {field: duration, value: 40.0}
    grid:                           # every combination of the listed values
      - {field: compensator.initial_error, values: [0.0, 0.3, 0.6, 0.9]}
      - {field: compensator.mode, values: [adaptive, fixed, none]}
    samples: 5                      # random draws per grid point
    seed: 1
    random:
      - {field: "initial_q[0]", distribution: normal, std: 0.05, add_to_base: true}
      - {field: "initial_q[2]", distribution: uniform, low: -0.2, high: 0.2,
         add_to_base: true}
    obstacle_layout: {count: [1, 3]}   # random obstacles for each sample (layouts.py)

A field is named by its dotted path in :class:`~drake_mm.schema.Scenario`, with list
indices: ``controller.K``, ``initial_q``, ``initial_q[2]``, ``obstacles[0].position``,
``simulator.max_step_size``.  A value is a number, a string, a boolean or a list of
numbers; it is converted to the field's type by pydrake's YAML loader (a value the
field cannot take is an error naming the field).

:func:`expand_sweep` turns a spec into the list of runs: cases (each a base file and
changes, optional) x the grid (the product of its axes, the last axis fastest) x
``samples`` random draws.  Sample k draws from ``numpy.random.SeedSequence([seed,
k])``, the same at every grid point and case (common random numbers: the compared
runs differ only in what the grid varies).
"""

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import re
import typing
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load_typed

from drake_mm.studies.layouts import LayoutError, ObstacleLayout, obstacle_layout

__all__ = [
    "DEFAULT_METRICS",
    "Assignment",
    "Case",
    "GridAxis",
    "RandomDraw",
    "RunRequest",
    "SweepError",
    "SweepSpec",
    "content_key",
    "expand_sweep",
    "get_field",
    "load_sweep",
    "resolve_base",
    "scenario_key",
    "set_field",
]

#: A value of a field: a number, a string, a boolean or a list of numbers.
Value = list[float] | float | int | bool | str

#: The main metrics of a sweep (figures, final table) unless the file names others.
DEFAULT_METRICS = ["rms_error_second_half_m", "rms_v_tilde", "v_ref_peak_ratio"]

DISTRIBUTIONS = ("uniform", "normal", "choice")


class SweepError(ValueError):
    """A sweep file that cannot be expanded; the message names the entry and field."""


@dataclasses.dataclass
class Assignment:
    """``field: value``: one change made to a scenario.

    Attributes
    ----------
    field : dotted path of the scenario field (``compensator.initial_error``).
    value : its new value.
    """

    field: str = ""
    value: Value = 0.0


@dataclasses.dataclass
class GridAxis:
    """One axis of the grid: the values a field takes.

    Attributes
    ----------
    field : dotted path of the scenario field.
    values : the values, each run takes one.
    """

    field: str = ""
    values: list[Value] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class RandomDraw:
    """A field drawn at random for each sample.

    Attributes
    ----------
    field : dotted path of a number field (or a list entry, ``initial_q[0]``); for
        ``choice``, of any field.
    distribution : "uniform" (``low``, ``high``), "normal" (``mean``, ``std``) or
        "choice" (one of ``choices``, equally likely).
    low, high : bounds of the uniform draw.
    mean, std : of the normal draw.
    choices : the values of a choice.
    add_to_base : the drawn number is added to the field's value in the run's
        scenario (before the draw) instead of replacing it (uniform and normal).
    """

    field: str = ""
    distribution: str = "uniform"
    low: float = 0.0
    high: float = 1.0
    mean: float = 0.0
    std: float = 1.0
    choices: list[Value] = dataclasses.field(default_factory=list)
    add_to_base: bool = False


@dataclasses.dataclass
class Case:
    """A named variant: its own base file (optional) and changes.

    Attributes
    ----------
    name : the case's name (a column of results.csv).
    base : scenario file of the case (default: the sweep's ``base``).
    set : changes made to the case's scenario.
    """

    name: str = ""
    base: str = ""
    set: list[Assignment] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class SweepSpec:
    """A sweep: a base scenario and what to vary.

    Attributes
    ----------
    description : one line for reports.
    base : the base scenario: a packaged experiment's name (``trajectory_tracking``)
        or a scenario file, relative to the sweep file.
    set : changes made to every run (after the case's, before the grid's).
    cases : named variants (optional); the grid and the samples run for each.
    grid : axes whose values are combined (every combination).
    samples : random draws per grid point (>= 1; 1 with no ``random`` and no
        ``obstacle_layout``: the grid alone).
    seed : seed of the random draws and layouts.
    random : fields drawn for each sample.
    obstacle_layout : random obstacles for each sample (see
        :func:`drake_mm.studies.layouts.obstacle_layout`); none if absent.
    metrics : the main metrics (keys of a run's summary metrics): figures and the
        final table.
    group_by : a varied field whose values colour the figures (e.g.
        ``compensator.mode``); "" for none.
    """

    description: str = ""
    base: str = ""
    set: list[Assignment] = dataclasses.field(default_factory=list)
    cases: list[Case] = dataclasses.field(default_factory=list)
    grid: list[GridAxis] = dataclasses.field(default_factory=list)
    samples: int = 1
    seed: int = 0
    random: list[RandomDraw] = dataclasses.field(default_factory=list)
    obstacle_layout: ObstacleLayout | None = None
    metrics: list[str] = dataclasses.field(default_factory=lambda: list(DEFAULT_METRICS))
    group_by: str = ""


@dataclasses.dataclass
class RunRequest:
    """One run of a sweep, ready to submit.

    Attributes
    ----------
    index : position in the sweep (0-based).
    run_id : the run's name and folder (``run0007``).
    scenario : the run's :class:`~drake_mm.schema.Scenario` (its name is ``run_id``).
    scenario_yaml : the scenario as YAML text, every default filled in (what the
        worker runs and what ``scenario.yaml`` holds).
    key : hash of the scenario's content, name and description aside
        (:func:`content_key`): a finished run with the same key is not redone.
    values : the varied values of this run (case, grid fields, drawn fields, sample).
    invalid : the validation message when the scenario cannot be run, else None.
    resolved : whether ``scenario`` is resolved (every default filled, checked:
        :func:`~drake_mm.pipeline.resolve.resolve`); a batch resolves the others before
        it submits them, and a worker checks nothing again.
    """

    index: int
    run_id: str
    scenario: object
    scenario_yaml: str
    key: str
    values: dict
    invalid: str | None = None
    resolved: bool = False


# ----------------------------------------------------------------------------
# loading
# ----------------------------------------------------------------------------
def load_sweep(path) -> SweepSpec:
    """Load a sweep YAML file (unknown keys and wrong types are errors).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    SweepError
        For a malformed file (the message names the file and pydrake's reason).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file not found: {path}")
    try:
        return yaml_load_typed(schema=SweepSpec, filename=str(path), defaults=SweepSpec())
    except (RuntimeError, ValueError, TypeError, AssertionError) as err:
        raise SweepError(f"{path}: {err}") from err


def resolve_base(base: str, sweep_dir) -> Path:
    """The scenario file named by ``base``: a path (relative to ``sweep_dir``) if it
    has a suffix or a folder, else the packaged experiment of that name (also a shipped
    robot's, ``cyton7/trajectory_tracking``)."""
    from drake_mm.scenarios import ROBOT_FOLDERS, experiment_path

    if not base:
        raise SweepError("base = '': the sweep (or the case) names no base scenario")
    path = Path(base)
    packaged_robot = (len(path.parts) == 2 and path.parts[0] in ROBOT_FOLDERS
                      and not path.suffix)
    if (path.suffix or path.name != base) and not packaged_robot:
        return path if path.is_absolute() else Path(sweep_dir) / path

    try:
        return experiment_path(base)
    except FileNotFoundError as err:
        raise SweepError(f"base = {base!r}: {err}") from err


# ----------------------------------------------------------------------------
# fields by dotted path
# ----------------------------------------------------------------------------
_PART = re.compile(r"^([A-Za-z_]\w*)((?:\[\d+\])*)$")


def _tokens(path: str) -> list:
    if not isinstance(path, str) or not path:
        raise SweepError(f"field = {path!r}: name a scenario field (e.g. controller.K)")
    out = []
    for part in path.split("."):
        m = _PART.match(part)
        if m is None:
            raise SweepError(f"field = {path!r}: {part!r} is not a field name with "
                             "optional [index]")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return out


def _field_types(cls) -> dict:
    if dataclasses.is_dataclass(cls):
        return typing.get_type_hints(cls)
    fields = getattr(cls, "__fields__", None)   # pydrake's bound structs (SimulatorConfig)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return {}


def _walk(scenario, path: str):
    """(parent object, last token, type of the field) of ``path`` in ``scenario``."""
    tokens = _tokens(path)
    obj, typ, where = scenario, type(scenario), "Scenario"
    for k, tok in enumerate(tokens):
        if isinstance(tok, int):
            if typing.get_origin(typ) is not list or not isinstance(obj, list):
                raise SweepError(f"field = {path!r}: {where} is not a list")
            if tok >= len(obj):
                raise SweepError(f"field = {path!r}: {where} has {len(obj)} entries, no "
                                 f"[{tok}]")
            parent, typ = obj, typing.get_args(typ)[0]
        else:
            types = _field_types(typ)
            if tok not in types:
                raise SweepError(f"field = {path!r}: {where} has no field {tok!r}"
                                 + (f" (fields: {', '.join(types)})" if types else ""))
            parent, typ = obj, types[tok]
        where = f"{where}[{tok}]" if isinstance(tok, int) else \
            (tok if where == "Scenario" else f"{where}.{tok}")
        if k == len(tokens) - 1:
            return parent, tok, typ
        obj = parent[tok] if isinstance(tok, int) else getattr(parent, tok)
    raise RuntimeError("unreachable: the loop returns at the last token")


def get_field(scenario, path: str):
    """The value of the field ``path`` (dotted, with list indices) of ``scenario``."""
    parent, tok, _ = _walk(scenario, path)
    return parent[tok] if isinstance(tok, int) else getattr(parent, tok)


def _convert(value, typ, current, path: str):
    """``value`` as the field type ``typ``, by pydrake's YAML loader."""
    holder = dataclasses.make_dataclass("FieldValue", [("value", typ)])
    try:
        text = yaml_dump({"value": value})
        return yaml_load_typed(schema=holder, data=text,
                               defaults=holder(copy.deepcopy(current))).value
    except (RuntimeError, ValueError, TypeError) as err:
        raise SweepError(f"field {path!r} = {value!r}: not a valid value for the field "
                         f"({err})") from err


def set_field(scenario, path: str, value) -> None:
    """Set the field ``path`` (dotted, with list indices) of ``scenario`` to ``value``,
    converted to the field's type.

    Raises
    ------
    SweepError
        For an unknown field, an index out of range or a value the field cannot take.
    """
    parent, tok, typ = _walk(scenario, path)
    current = parent[tok] if isinstance(tok, int) else getattr(parent, tok)
    new = _convert(value, typ, current, path)
    if isinstance(tok, int):
        parent[tok] = new
    else:
        setattr(parent, tok, new)


# ----------------------------------------------------------------------------
# expansion
# ----------------------------------------------------------------------------
def scenario_key(scenario_yaml: str) -> str:
    """The key of a run: SHA-256 of its scenario's YAML text (hex)."""
    return hashlib.sha256(scenario_yaml.encode()).hexdigest()


def _plain_fields(obj):
    """Dataclasses and pydrake's bound structs as dicts of plain values."""
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain_fields(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    fields = getattr(type(obj), "__fields__", None)
    if fields is not None:
        return {f.name: _plain_fields(getattr(obj, f.name)) for f in fields}
    if isinstance(obj, (list, tuple)):
        return [_plain_fields(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    return obj


def content_key(scenario) -> str:
    """The key of a run's content: SHA-256 of its scenario's fields (canonical JSON)
    without its ``name`` and ``description``, which only label the run."""
    fields = _plain_fields(scenario)
    fields.pop("name", None)
    fields.pop("description", None)
    text = json.dumps(fields, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(value):
    """A value for results.csv / JSON: numpy scalars as Python numbers."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


#: The most runs one sweep file may expand to (ours): each is validated and stored on
#: expansion, so a typo of a sample count is refused at once, not after minutes.
MAX_RUNS = 100_000


def run_count(spec: SweepSpec) -> int:
    """cases x grid points x samples: the runs the sweep expands to."""
    n = max(1, len(spec.cases)) * spec.samples
    for axis in spec.grid:
        n *= len(axis.values)
    return n


def _check_spec(spec: SweepSpec) -> None:
    if spec.samples < 1:
        raise SweepError(f"samples = {spec.samples}: must be >= 1")
    if run_count(spec) > MAX_RUNS:
        raise SweepError(
            f"samples = {spec.samples}: the sweep would have {run_count(spec)} runs "
            f"({max(1, len(spec.cases))} case(s) x {run_count(spec) // max(1, len(spec.cases)) // spec.samples} "
            f"grid point(s) x {spec.samples} sample(s)); at most {MAX_RUNS} per sweep file")
    names = [c.name for c in spec.cases]
    if any(not n for n in names) or len(set(names)) != len(names):
        raise SweepError(f"cases: every case needs a name of its own (names: {names})")
    fields = [a.field for a in spec.grid] + [r.field for r in spec.random]
    dup = sorted({f for f in fields if fields.count(f) > 1})
    if dup:
        raise SweepError(f"field(s) {dup} varied twice (grid and random)")
    for i, axis in enumerate(spec.grid):
        if not axis.values:
            raise SweepError(f"grid[{i}] ({axis.field}): values = []: give at least one")
    for i, r in enumerate(spec.random):
        where = f"random[{i}] ({r.field})"
        if r.distribution not in DISTRIBUTIONS:
            raise SweepError(f"{where}.distribution = {r.distribution!r}: allowed "
                             f"{DISTRIBUTIONS}")
        if r.distribution == "uniform" and not (np.isfinite(r.low) and np.isfinite(r.high)
                                                and r.low <= r.high):
            raise SweepError(f"{where}: low = {r.low}, high = {r.high}: need finite "
                             "low <= high")
        if r.distribution == "normal" and not (np.isfinite(r.mean) and np.isfinite(r.std)
                                               and r.std >= 0):
            raise SweepError(f"{where}: mean = {r.mean}, std = {r.std}: need finite "
                             "values, std >= 0")
        if r.distribution == "choice" and not r.choices:
            raise SweepError(f"{where}.choices = []: give at least one")
    if spec.obstacle_layout is not None:
        try:
            spec.obstacle_layout.validate()
        except LayoutError as err:
            raise SweepError(str(err)) from err
    if spec.group_by and spec.group_by not in ["case"] + fields:
        raise SweepError(f"group_by = {spec.group_by!r}: not a varied field (varied: "
                         f"{['case'] + fields if spec.cases else fields})")


def _apply(scenario, assignments, where: str) -> None:
    for j, a in enumerate(assignments):
        try:
            set_field(scenario, a.field, a.value)
        except SweepError as err:
            raise SweepError(f"{where}[{j}]: {err}") from err


def _draw(scenario, r: RandomDraw, rng, where: str):
    if r.distribution == "choice":
        value = r.choices[int(rng.integers(len(r.choices)))]
    else:
        x = rng.uniform(r.low, r.high) if r.distribution == "uniform" \
            else rng.normal(r.mean, r.std)
        if r.add_to_base:
            try:
                base = get_field(scenario, r.field)
            except SweepError as err:
                raise SweepError(f"{where}: {err}") from err
            if isinstance(base, bool) or not isinstance(base, (int, float)):
                raise SweepError(f"{where}: add_to_base needs a number field, "
                                 f"{r.field} = {base!r}")
            x = base + x
        value = float(x)
    try:
        set_field(scenario, r.field, value)
    except SweepError as err:
        raise SweepError(f"{where}: {err}") from err
    return get_field(scenario, r.field)


def expand_sweep(spec: SweepSpec, sweep_dir=".", *, duration=None, check=True,
                 progress=None) -> list[RunRequest]:
    """The runs of a sweep, in order: cases x grid (last axis fastest) x samples.

    Parameters
    ----------
    spec : the :class:`SweepSpec`.
    sweep_dir : folder the relative ``base`` paths start from (the sweep file's).
    duration : if given, every run's duration (s), set last.
    check : resolve each run (:func:`drake_mm.pipeline.resolve.resolve`); a scenario
        it refuses becomes a run with ``invalid`` set (recorded as failed, never
        submitted).
    progress : if given, called as ``progress(done, total)`` after each run (the
        expansion and its checks take tens of milliseconds a run: minutes for a large
        sweep).

    Raises
    ------
    SweepError
        For an error in the sweep file itself (unknown field, a value a field cannot
        take, a missing base file, two identical runs).
    """
    from drake_mm.pipeline.scenario import dump_scenario, load_scenario
    from drake_mm.pipeline.resolve import resolve

    _check_spec(spec)
    bases: dict = {}

    def base_scenario(name):
        path = resolve_base(name, sweep_dir)
        if path not in bases:
            try:
                bases[path] = load_scenario(path)
            except (FileNotFoundError, RuntimeError, ValueError, TypeError) as err:
                raise SweepError(f"base = {name!r}: {err}") from err
        return copy.deepcopy(bases[path])

    total = run_count(spec)
    cases = spec.cases or [None]
    grid_values = [axis.values for axis in spec.grid]
    runs: list[RunRequest] = []
    seen: dict = {}
    index = 0
    for case in cases:
        for point in itertools.product(*grid_values):
            for k in range(spec.samples):
                sc = base_scenario(case.base if case is not None and case.base else spec.base)
                values = {}
                if case is not None:
                    values["case"] = case.name
                    _apply(sc, case.set, f"cases[{case.name!r}].set")
                _apply(sc, spec.set, "set")
                for i, (axis, v) in enumerate(zip(spec.grid, point)):
                    _apply(sc, [Assignment(axis.field, v)], f"grid[{i}]")
                    values[axis.field] = _plain(get_field(sc, axis.field))
                draws_seq, layout_seq = np.random.SeedSequence([spec.seed, k]).spawn(2)
                rng = np.random.default_rng(draws_seq)
                for i, r in enumerate(spec.random):
                    values[r.field] = _plain(_draw(sc, r, rng, f"random[{i}]"))
                invalid = None
                if spec.obstacle_layout is not None:
                    try:
                        sc.obstacles = obstacle_layout(
                            sc, spec.obstacle_layout, np.random.default_rng(layout_seq))
                        values["obstacles"] = len(sc.obstacles)
                    except LayoutError as err:
                        invalid = str(err)
                        values["obstacles"] = 0
                if duration is not None:
                    sc.duration = float(duration)
                if spec.samples > 1:
                    values["sample"] = k
                run_id = f"run{index:04d}"
                key = content_key(sc)
                sc.name = run_id
                sc.description = ", ".join(f"{f} = {v}" for f, v in values.items())
                resolved = False
                if check and invalid is None:
                    try:
                        sc = resolve(sc).scenario
                        resolved = True
                    except ValueError as err:  # ScenarioError: recorded, not raised
                        invalid = str(err)
                text = dump_scenario(sc)
                if key in seen:
                    raise SweepError(
                        f"runs {seen[key]} and {run_id} are the same scenario "
                        f"({values}): the varied values give no change; remove the "
                        "duplicate (e.g. samples > 1 with nothing random)")
                seen[key] = run_id
                runs.append(RunRequest(index=index, run_id=run_id, scenario=sc,
                                       scenario_yaml=text, key=key, values=values,
                                       invalid=invalid, resolved=resolved))
                index += 1
                if progress is not None:
                    progress(index, total)
    return runs
