"""Fuzzing the scenario loader: mutations of the paper's scenario files.

Hypothesis (seeded) mutates the four files of ``drake_mm/scenarios``: keys deleted or
renamed, values replaced by ones of the wrong type, random numbers, NaN and inf, null;
and the text itself truncated, spliced with random bytes, lines dropped or re-indented.
Every mutation goes to the loader and the checks (in this process) and to the command
line (``drake-mm run FILE --check``, in this process): the only outcomes allowed are a
:class:`ScenarioError` naming the file and a field of the schema (or, for text that is
not YAML, the line and column) with exit status 2 and one line on stderr, or a scenario
that validates (exit 0).  The first distinct ones that validate (at most
:data:`MAX_RUNS`) are then run for 1 s, all in one ``drake-mm run`` process: each must
write its log and summary, complete or stopped by a guard, never by another exception.
"""

import copy
import dataclasses
import io
import json
import math
import re
import subprocess
import sys
import typing
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_mm import cli
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.batch_checks import load_checked
from drake_mm.pipeline.scenario import ScenarioError, dump_scenario, load_scenario
from drake_mm.pipeline.validation import check_scenario
from drake_mm.schema import Scenario

EXAMPLES = 300
MAX_RUNS = 10
FILES = sorted(SCENARIOS_DIR.glob("*.yaml"))
TEXTS = {p.stem: p.read_text() for p in FILES}
DATA = {stem: yaml.safe_load(text) for stem, text in TEXTS.items()}

#: Outcomes of a stopped 1 s run that are the guards' (a clean stop, named): a bound
#: of ``guards``, a non-finite input of a Python block, or a NaN force refused by Drake
#: with the first non-finite signal named (e.g. an adaptation gain gamma so small that
#: chi_hat diverges within the integrator's steps).
GUARD_STOPS = ("guards.", "not finite", "diverged", "first non-finite signal")


# ----------------------------------------------------------------------------
# the schema's fields, to check that an error names a real one
# ----------------------------------------------------------------------------
def _field_type(path: str):
    """The schema type at a dotted path like ``obstacles[0].position[1]``, or None."""
    schema = Scenario
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", path):
        if part.startswith("["):
            if typing.get_origin(schema) is not list:
                return None
            (schema,) = typing.get_args(schema)
            continue
        if dataclasses.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
        elif hasattr(schema, "__fields__"):
            hints = {f.name: f.type for f in schema.__fields__}
        else:
            return None
        if part not in hints:
            return None
        schema = hints[part]
    return schema


def _names_a_field(err: ScenarioError) -> bool:
    """The error names a field of the schema; an unknown key is named as written, in a
    section that exists."""
    if not err.field:
        return False
    if "unknown key" in err.message:
        parent = err.field.rpartition(".")[0]
        return parent == "" or _field_type(parent) is not None
    return _field_type(err.field) is not None


def _located(err: ScenarioError) -> bool:
    """A file-level error (not YAML, empty, not a mapping): the line, or what is wrong
    with the file as a whole."""
    return err.field == "" and (err.line is not None or "empty" in err.message)


# ----------------------------------------------------------------------------
# mutations
# ----------------------------------------------------------------------------
def _slots(data, prefix=()):
    """Every (path of keys/indices) in a YAML data tree."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield (*prefix, k)
            yield from _slots(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield (*prefix, i)
            yield from _slots(v, (*prefix, i))


def _parent(data, path):
    for key in path[:-1]:
        data = data[key]
    return data


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-10 ** 6, 10 ** 6),
    st.sampled_from([0, -1, 1, 1e-9, 1e-7, 1e9, 1e300, -1e300, 2 ** 31, 0.5, 3.0]),
)
WRONG = st.one_of(
    st.none(), st.booleans(), st.text(max_size=8), st.just([]), st.just({}),
    st.lists(NUMBERS, max_size=4), st.dictionaries(st.text(max_size=5), NUMBERS, max_size=2),
    st.just("nan"), st.just([[1, 2], [3]]),
)


@st.composite
def data_mutation(draw):
    stem = draw(st.sampled_from(sorted(DATA)))
    data = copy.deepcopy(DATA[stem])
    for _ in range(draw(st.integers(1, 3))):
        slots = list(_slots(data))
        if not slots:
            break
        path = draw(st.sampled_from(slots))
        parent, key = _parent(data, path), path[-1]
        kind = draw(st.sampled_from(["delete", "rename", "number", "number", "wrong",
                                     "nonfinite", "null", "scale"]))
        if kind == "delete":
            del parent[key]
        elif kind == "rename" and isinstance(parent, dict):
            new = draw(st.sampled_from([str(key).upper(), str(key) + "s", "x" + str(key),
                                        str(key)[:-1] or "k"]))
            parent[new] = parent.pop(key)
        elif kind == "number":
            parent[key] = draw(NUMBERS)
        elif kind == "nonfinite":
            parent[key] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif kind == "null":
            parent[key] = None
        elif kind == "scale" and isinstance(parent[key], (int, float)) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 0.5, 2, 10, 1e3]))
        else:
            parent[key] = copy.deepcopy(draw(WRONG))  # st.just() gives one shared object
    return yaml.safe_dump(data, sort_keys=False).encode()


@st.composite
def text_mutation(draw):
    stem = draw(st.sampled_from(sorted(TEXTS)))
    raw = TEXTS[stem].encode()
    kind = draw(st.sampled_from(["truncate", "bytes", "replace", "drop_line", "indent"]))
    if kind == "truncate":
        return raw[:draw(st.integers(0, len(raw)))]
    pos = draw(st.integers(0, len(raw)))
    if kind == "bytes":
        return raw[:pos] + draw(st.binary(min_size=1, max_size=8)) + raw[pos:]
    if kind == "replace":
        return raw[:pos] + draw(st.binary(min_size=1, max_size=4)) + raw[pos + 4:]
    lines = raw.split(b"\n")
    k = draw(st.integers(0, len(lines) - 1))
    if kind == "drop_line":
        del lines[k]
    else:
        lines[k] = draw(st.sampled_from([b" ", b"  ", b"\t", b""])) + lines[k].lstrip()
    return b"\n".join(lines)


# ----------------------------------------------------------------------------
# the test
# ----------------------------------------------------------------------------
def _cli_check(path):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = cli.main(["run", str(path), "--check"])
    return status, out.getvalue(), err.getvalue()


def test_mutated_scenarios_give_a_named_error_or_a_run(tmp_path):
    valid = {}
    stats = {"error": 0, "valid": 0}
    f = tmp_path / "mutant.yaml"

    @settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.one_of(data_mutation(), text_mutation()))
    def check(raw):
        f.write_bytes(raw)
        # The loader and the checks: a named ScenarioError or a valid scenario.
        try:
            sc = load_scenario(f)
            check_scenario(sc)
            outcome = None
        except ScenarioError as err:
            outcome = err
        if outcome is not None:
            assert _names_a_field(outcome) or _located(outcome), repr(str(outcome))
        # The command line: status 2 and one line, or 0.
        status, stdout, stderr = _cli_check(f)
        assert "Traceback" not in stderr
        if outcome is not None:
            stats["error"] += 1
            assert status == 2, (status, stdout, stderr)
            errors = [ln for ln in stderr.splitlines() if ln.startswith("drake-mm: error")]
            assert len(errors) == 1 and errors[0].startswith(f"drake-mm: error in {f}"), \
                stderr
            return
        stats["valid"] += 1
        assert status == 0 and "ok;" in stdout, (status, stdout, stderr)
        key = dump_scenario(sc)
        if len(valid) < MAX_RUNS and key not in valid:
            try:
                load_checked(f, duration=1.0)  # the run below is 1 s long
            except ScenarioError:
                return
            valid[key] = sc

    check()
    assert stats["error"] > EXAMPLES // 3 and stats["valid"] >= MAX_RUNS, stats

    # The first distinct valid mutations, 1 s each, in one process of the command line.
    out = tmp_path / "out"
    files = []
    for k, sc in enumerate(valid.values()):
        sc = copy.deepcopy(sc)
        sc.name = f"mutant_{k}"
        files.append(tmp_path / f"mutant_{k}.yaml")
        files[-1].write_text(dump_scenario(sc))
    res = subprocess.run([sys.executable, "-m", "drake_mm", "run", *map(str, files), "--out",
                          str(out), "--duration", "1", "--no-figures", "-q"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode in (0, 1), res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    for k in range(len(files)):
        run_dir = out / f"mutant_{k}"
        summary = json.loads((run_dir / "summary.json").read_text())
        log = np.load(run_dir / "log.npz")
        if summary["complete"]:
            assert summary["simulated_s"] == 1.0 and len(log["t"]) >= 2
        else:
            assert any(g in summary["stopped_because"] for g in GUARD_STOPS), summary
