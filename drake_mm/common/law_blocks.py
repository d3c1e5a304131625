"""One law, two implementations: a block built from plain functions of its signals.

A block of the diagram is described once by a :class:`LawBlock`: its input ports
(name and size), an optional continuous state with its dynamics ``x_dot = f(x, u)``,
and its output ports, each ``y = g(x, u)``.  The functions are written with numpy
operations only (``np.tanh``, ``@``, indexing), so they run on float arrays *and* on
arrays of ``pydrake.symbolic`` expressions.  From that one description

- :func:`build_python` makes a pydrake ``LeafSystem`` that calls the functions on
  numpy arrays (the reference implementation, readable in a debugger);
- :func:`build_symbolic` calls the same functions once on symbolic variables and
  makes C++ systems of the expressions (no Python at run time), behind a Diagram with
  the same name and the same ports: an ``AffineSystem`` whose matrices are read off
  the expressions when the law is affine in its state and inputs (Drake's
  ``DecomposeAffineExpressions``: a few matrix products per evaluation), a
  ``SymbolicVectorSystem`` otherwise.

:func:`build_block` picks one of them by the diagram's implementation switch.  Both
are one box in the Graphviz picture of a diagram; a block's continuous state is set
the same way in both (``block.GetMyMutableContextFromRoot(root).SetContinuousState``).
A ``SymbolicVectorSystem``'s default state is zero: :func:`set_initial_state` puts a
block's ``initial_state`` into a context (the LeafSystem has it by default), and
:func:`default_context` makes a context of a block alone with it.

A ``SymbolicVectorSystem`` without state ends the process (a failed ``DRAKE_DEMAND``,
``SystemExit`` in pydrake) inside a diagram that integrates continuous states
(``docs/symbolic_vector_system_without_state.md``): a stateless block's
SymbolicVectorSystems carry one constant state (derivative 0) that no output reads
(an AffineSystem needs none).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np
from pydrake.symbolic import (
    DecomposeAffineExpressions,
    Expression,
    ExpressionKind,
    MakeVectorVariable,
)
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, Multiplexer, SymbolicVectorSystem

from drake_mm.common.errors import check_finite
from drake_mm.common.checks import require

IMPLEMENTATIONS = ("symbolic", "python")


@dataclasses.dataclass
class Output:
    """One output port ``y = fn(x, **inputs)``.

    Attributes
    ----------
    size : number of entries.
    fn : ``fn(x, **u)`` returning ``size`` values; ``x`` is the state (an empty array for
        a stateless block) and ``u`` holds the inputs named in ``reads``.
    reads : names of the inputs the output depends on (its prerequisites; fewer
        inputs mean fewer re-evaluations and no false algebraic loops).
    group : stateless blocks, symbolic implementation: outputs with the same group are
        one SymbolicVectorSystem (evaluated together; fewer systems and dummy states);
        None: a system of its own.
    """

    size: int
    fn: Callable
    reads: tuple = ()
    group: str | None = None


@dataclasses.dataclass
class Stage:
    """An intermediate signal of a stateful block, ``s = fn(x, **reads)``.

    Computed once per evaluation and read, by its name, by the dynamics, by the outputs
    that name it in their ``reads`` and by later stages.  A stage is what a compiler's
    common subexpression is: in the symbolic implementation it is a C++ system of its
    own whose output the next systems read, so that a law whose terms share large
    subexpressions (a clipped estimate, a regressor, a projected rate) does not
    evaluate them once per occurrence in every expression tree.

    Attributes
    ----------
    size : number of entries.
    fn : ``fn(x, **u)`` returning ``size`` values; ``u`` holds the inputs and earlier
        stages named in ``reads``.
    reads : names of inputs or of earlier stages.
    """

    size: int
    fn: Callable
    reads: tuple = ()


@dataclasses.dataclass
class LawBlock:
    """A block's ports and laws, from which both implementations are built.

    Attributes
    ----------
    name : the system's name in the diagram (the paper's block name).
    inputs : input port name -> size, in port order.
    outputs : output port name -> :class:`Output`, in port order.
    initial_state : the default continuous state (empty: stateless).
    dynamics : ``dynamics(x, **u)`` -> x_dot (all inputs passed), or None when stateless.
    check_inputs : the Python implementation raises
        :class:`~drake_mm.common.errors.NonFiniteSignal` naming the block and the port
        when an input it reads is NaN or inf.
    infinite_allowed : inputs where +-inf is a legal value (e.g. "no obstacle seen"):
        only NaN raises there.
    stages : stage name -> :class:`Stage`, in evaluation order (stateful blocks only);
        ``dynamics`` then receives every stage as a keyword argument too.
    """

    name: str
    inputs: dict
    outputs: dict
    initial_state: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    dynamics: Callable | None = None
    check_inputs: bool = True
    infinite_allowed: tuple = ()
    stages: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.initial_state = np.asarray(self.initial_state, dtype=float).reshape(-1)
        require((self.dynamics is None) == (self.initial_state.size == 0), self.name)
        require(not self.stages or self.dynamics is not None,
                f"{self.name}: stages need a stateful block")
        known = set(self.inputs)
        require(not self.stages or "x" not in known, f"{self.name}: an input named x")
        for name, stage in self.stages.items():
            require(name not in known and name != "x", f"{self.name}: stage name {name!r}")
            require(set(stage.reads) <= known, (self.name, name, stage.reads))
            known.add(name)
        for out in self.outputs.values():
            require(set(out.reads) <= known, (self.name, out.reads))
        require(set(self.infinite_allowed) <= set(self.inputs), self.infinite_allowed)

    @property
    def num_states(self) -> int:
        return int(self.initial_state.size)

    def needs(self, names) -> tuple[list, list]:
        """The inputs and the stages (each in declaration order) that signals ``names``
        (inputs or stages) need, stages' own reads included."""
        wanted, todo = set(), list(names)
        while todo:
            name = todo.pop()
            if name not in wanted:
                wanted.add(name)
                if name in self.stages:
                    todo.extend(self.stages[name].reads)
        return ([n for n in self.inputs if n in wanted],
                [n for n in self.stages if n in wanted])


class PythonLawSystem(LeafSystem):
    """The :class:`LawBlock` as a LeafSystem calling its functions on numpy arrays."""

    def __init__(self, block: LawBlock):
        super().__init__()
        self.block = block
        self._in = {name: self.DeclareVectorInputPort(name, n)
                    for name, n in block.inputs.items()}
        n = block.num_states
        if n:
            self.DeclareContinuousState(BasicVector(block.initial_state), 0, 0, n)
        for name, out in block.outputs.items():
            deps = {self._in[r].ticket() for r in block.needs(out.reads)[0]}
            if n:
                deps.add(self.all_state_ticket())
            if not deps:
                deps = {self.nothing_ticket()}
            self.DeclareVectorOutputPort(name, out.size, self._make_calc(out),
                                         prerequisites_of_calc=deps)

    def _eval(self, context, names):
        u = {}
        for name in names:
            value = self._in[name].Eval(context)
            # One dot product is NaN/inf when any entry is (or overflows: then the
            # full check below finds nothing and lets it pass).
            if self.block.check_inputs and not math.isfinite(value @ value):
                if name not in self.block.infinite_allowed or np.isnan(value).any():
                    check_finite(self.get_name(), name, value, context.get_time())
            u[name] = value
        return u

    def _state(self, context):
        if not self.block.num_states:
            return np.zeros(0)
        return context.get_continuous_state_vector().CopyToVector()

    def _signals(self, context, x, names) -> dict:
        """The inputs and stages ``names`` (with what they need) at ``context``."""
        inputs, stages = self.block.needs(names)
        values = self._eval(context, inputs)
        for name in stages:
            stage = self.block.stages[name]
            values[name] = np.asarray(stage.fn(x, **{r: values[r] for r in stage.reads}),
                                      dtype=float).reshape(-1)
        return values

    def _make_calc(self, out: Output):
        def calc(context, output: BasicVector):
            x = self._state(context)
            u = self._signals(context, x, out.reads)
            output.SetFromVector(np.asarray(out.fn(x, **{r: u[r] for r in out.reads}),
                                            dtype=float))
        return calc



class StatefulPythonLawSystem(PythonLawSystem):
    """A :class:`PythonLawSystem` with continuous state: its dynamics run in Python.

    (A stateless block has no ``DoCalcTimeDerivatives`` at all, so the integrator does
    not call into Python for it at every step.)
    """

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = self._state(context)
        u = self._signals(context, x, [*self.block.inputs, *self.block.stages])
        x_dot = self.block.dynamics(x, **u)
        derivatives.get_mutable_vector().SetFromVector(np.asarray(x_dot, dtype=float))


def _expressions(values, size: int, what: str) -> list:
    values = list(np.asarray(values, dtype=object).reshape(-1))
    require(len(values) == size, f"{what}: {len(values)} values, port has {size}")
    return [v if isinstance(v, Expression) else Expression(v) for v in values]


def _trace(fn, *args, **kwargs):
    """``fn`` called on arrays of symbolic variables.

    Drake's ``Expression`` holds a non-constant as a NaN-boxed pointer and does its
    arithmetic speculatively in floating point, which raises the FPU's "invalid" flag;
    numpy's loops over object arrays report that flag as a (false) ``RuntimeWarning:
    invalid value encountered``.  It is silenced while tracing.
    """
    with np.errstate(invalid="ignore"):
        return fn(*args, **kwargs)


def build_python(block: LawBlock) -> PythonLawSystem:
    """The LeafSystem implementation of ``block`` (named ``block.name``)."""
    system = (StatefulPythonLawSystem if block.num_states else PythonLawSystem)(block)
    system.set_name(block.name)
    return system


def _same(a, b) -> bool:
    """Whether the expression lists ``a`` and ``b`` are the same, entry by entry."""
    return len(a) == len(b) and all(x.EqualTo(y) for x, y in zip(a, b))


def _used(names, u, expressions) -> list:
    """The signals among ``names`` whose variables (``u[name]``) appear in ``expressions``."""
    free = set()
    for e in expressions:
        free |= {v.get_id() for v in e.GetVariables()}
    return [n for n in names if any(v.get_id() in free for v in u[n])]


def _affine_system(x, u, dynamics, outputs):
    """``x_dot = A x + B u + f0, y = C x + D u + y0`` as a C++ AffineSystem when the
    expressions are affine in the state ``x`` and the input ``u`` (arrays of
    variables), else None."""
    variables = np.concatenate([np.asarray(x, dtype=object).reshape(-1),
                                np.asarray(u, dtype=object).reshape(-1)])
    n = len(x)
    try:
        if n:
            M_f, f0 = DecomposeAffineExpressions(np.asarray(dynamics, dtype=object),
                                                 variables)
        M_y, y0 = DecomposeAffineExpressions(np.asarray(outputs, dtype=object), variables)
    except RuntimeError:  # a non-linear expression
        return None
    if not n:
        M_f, f0 = np.zeros((0, len(variables))), np.zeros(0)
    return AffineSystem(M_f[:, :n], M_f[:, n:], f0, M_y[:, :n], M_y[:, n:], y0)


_STATE = "x"  # the signal name of a staged block's state, read by its stage systems
_STATE_PORT = object()  # the law's output of that state (never an output's name)


def build_symbolic(block: LawBlock):
    """The C++ implementation of ``block``: SymbolicVectorSystems of its expressions.

    A stateful block is one ``SymbolicVectorSystem`` (named ``<name>_law``) holding the
    state and every output; with :attr:`LawBlock.stages`, the law holds the state and
    gives the stages and outputs that read only the state, each other stage is a system
    of its own (named ``<name>_<stage>``) reading the law's state, the inputs and the
    earlier stages it uses and giving the outputs whose last stage it is, and the
    outputs that read no such stage are one system (``<name>_outputs``).  A stateless block
    has one per group of outputs (:attr:`Output.group`; by default one per output port,
    named after it), so that an output is evaluated only when it (or its group) is read.
    A system's input stacks only the signals its expressions use (an unused input would
    make Drake evaluate it, and see a feedthrough that is not there).  Returns a Diagram
    named ``block.name`` with the block's ports.
    """
    from pydrake.systems.primitives import Demultiplexer, PassThrough

    variables = {name: MakeVectorVariable(n, name) for name, n in block.inputs.items()}
    builder = DiagramBuilder()
    sources = {}  # an internal signal (the state, a stage) -> the port that gives it
    ports = {}  # output name -> the port that gives it
    wires = []  # (signal name, input port that reads it), connected once all exist

    def feed(system, names):
        """Wire the signals ``names`` (stacked in this order) to ``system``'s input."""
        sizes = [len(variables[n]) for n in names]
        if len(names) == 1:
            targets = [system.get_input_port()]
        else:
            mux = builder.AddNamedSystem(f"{system.get_name()}_inputs", Multiplexer(sizes))
            builder.Connect(mux.get_output_port(), system.get_input_port())
            targets = [mux.get_input_port(k) for k in range(len(names))]
        wires.extend(zip(names, targets))

    def add(system_name, x, dynamics, outputs, candidates) -> dict:
        """One system for ``outputs`` (name -> expressions) reading the signals among
        ``candidates`` they use; returns its port per output.  An affine law becomes an
        AffineSystem (its matrices read off the expressions), any other a
        SymbolicVectorSystem.  Outputs with the same expressions as an earlier one are
        that one's port (computed once)."""
        unique, alias = {}, {}
        for name, exprs in outputs.items():
            alias[name] = next((other for other, seen in unique.items()
                                if _same(seen, exprs)), name)
            if alias[name] == name:
                unique[name] = exprs
        outputs = unique
        flat = [e for exprs in outputs.values() for e in exprs]
        names = _used(candidates, variables, dynamics + flat)
        stacked = (np.concatenate([variables[n] for n in names]) if names
                   else np.zeros(0, object))
        system = _affine_system(x, stacked, dynamics, flat)
        if system is None:
            if not len(x):  # see the module docstring
                x = MakeVectorVariable(1, "unused")
                dynamics = [0.0 * x[0]]
            system = SymbolicVectorSystem(state=x, input=stacked, dynamics=dynamics,
                                          output=flat)
        system = builder.AddNamedSystem(system_name, system)
        if names:  # a SymbolicVectorSystem without input has no input port
            feed(system, names)
        if len(outputs) == 1:
            port = {next(iter(outputs)): system.get_output_port()}
        else:
            demux = builder.AddNamedSystem(f"{system_name}_outputs",
                                           Demultiplexer([len(e) for e in outputs.values()]))
            builder.Connect(system.get_output_port(), demux.get_input_port())
            port = {name: demux.get_output_port(k) for k, name in enumerate(outputs)}
        return {name: port[alias[name]] for name in alias}

    def expressions(name, out, x, given=None, signals=None):
        """``out``'s expressions, traced on ``signals`` (default: each signal's
        variables); ``given``: signals whose expressions replace those (a stage computed
        in the same system)."""
        values = {r: (variables if signals is None else signals)[r] for r in out.reads}
        values.update({r: v for r, v in (given or {}).items() if r in values})
        return _expressions(_trace(out.fn, x, **values), out.size, f"{block.name}.{name}")

    if block.num_states:
        n = block.num_states
        x = MakeVectorVariable(n, "x")
        signals = [*block.inputs, *block.stages]
    if block.num_states and not block.stages:
        dynamics = _expressions(_trace(block.dynamics, x, **variables), n,
                                f"{block.name} dynamics")
        ports.update(add(f"{block.name}_law", x, dynamics,
                         {name: expressions(name, out, x)
                          for name, out in block.outputs.items()}, signals))
    elif block.num_states:
        own = {name: out for name, out in block.outputs.items() if not out.reads}
        # Stages of the state alone are outputs of the law (no feedthrough), each other
        # stage a system of its own, which also gives the outputs whose last stage it is.
        of_state = [name for name, stage in block.stages.items() if not stage.reads]
        later = [name for name in block.stages if name not in of_state]
        rest = {name: out for name, out in block.outputs.items() if name not in own}
        last = {name: max((later.index(r) for r in out.reads if r in later), default=None)
                for name, out in rest.items()}
        # What the functions are traced on: an input's or a stage's variables, but a
        # stage's constant entries as the constants themselves (its system does not give
        # them, and the expressions reading them are simplified by them).
        traced = {name: variables[name] for name in block.inputs}
        full, values = {}, {}  # a stage's expressions: all of them, those its system gives
        for name, stage in block.stages.items():
            full[name] = _expressions(
                _trace(stage.fn, x, **{r: traced[r] for r in stage.reads}), stage.size,
                f"{block.name}.{name}")
            fresh = MakeVectorVariable(stage.size, name)
            constant = [e.get_kind() == ExpressionKind.Constant for e in full[name]]
            if all(constant):  # a system must give something: the entries as they are
                constant = [False] * stage.size
            traced[name] = np.array([e if c else Expression(v) for e, c, v in
                                     zip(full[name], constant, fresh)], dtype=object)
            variables[name] = np.array([v for v, c in zip(fresh, constant) if not c],
                                       dtype=object)
            values[name] = [e for e, c in zip(full[name], constant) if not c]
        dynamics = _expressions(_trace(block.dynamics, x, **traced), n,
                                f"{block.name} dynamics")

        def traced_output(name, given=None):
            return expressions(name, block.outputs[name], x, given, traced)

        # The systems after the law: each later stage's (with the outputs whose last stage
        # it is, computed from the stage's expressions) and one for the outputs that read
        # no later stage.
        plans = []
        for k, name in enumerate(later):
            given = {name: np.array(full[name], dtype=object)}
            plans.append((f"{block.name}_{name}", name,
                          {name: values[name], **{out: traced_output(out, given)
                                                  for out in rest if last[out] == k}}))
        tail = {name: traced_output(name) for name in rest if last[name] is None}
        if tail:
            plans.append((f"{block.name}_outputs", None, tail))
        # Each of those systems reads from the law only the state entries it uses.
        index = {v.get_id(): i for i, v in enumerate(x)}
        slices = []
        for system_name, _, outputs in plans:
            free = {v.get_id() for exprs in outputs.values() for e in exprs
                    for v in e.GetVariables()}
            used = sorted(index[i] for i in free if i in index)
            slices.append(f"{_STATE}[{system_name}]")
            variables[slices[-1]] = np.array([x[i] for i in used], dtype=object)
        law = add(f"{block.name}_law", x, dynamics,
                  {**{key: [Expression(v) for v in variables[key]]
                      for key in slices if len(variables[key])},
                   **{name: values[name] for name in of_state},
                   **{name: expressions(name, out, x) for name, out in own.items()}},
                  signals)
        for name in [*slices, *of_state]:
            if name in law:
                sources[name] = law.pop(name)
        ports.update(law)
        earlier = [*block.inputs, *of_state]
        for (system_name, stage, outputs), state in zip(plans, slices):
            given = add(system_name, np.zeros(0, object), [], outputs, [state, *earlier])
            if stage is not None:
                sources[stage] = given.pop(stage)
                earlier.append(stage)
            ports.update(given)
    else:
        groups = {}
        for name, out in block.outputs.items():
            groups.setdefault(out.group or name, {})[name] = expressions(name, out, np.zeros(0))
        for group, outputs in groups.items():
            ports.update(add(group, np.zeros(0, object), [], outputs, list(block.inputs)))
    for name, port in wires:
        if name in sources:
            builder.Connect(sources[name], port)
    for name in block.inputs:  # in the block's port order
        targets = [port for signal, port in wires if signal == name]
        if not targets:  # an input no law reads is still a port of the block
            sink = builder.AddNamedSystem(f"{name}_unused", PassThrough(block.inputs[name]))
            targets = [sink.get_input_port()]
        builder.ExportInput(targets[0], name)
        for port in targets[1:]:
            builder.ConnectInput(name, port)
    for name in block.outputs:  # in the block's port order
        builder.ExportOutput(ports[name], name)
    diagram = builder.Build()
    diagram.set_name(block.name)
    diagram.block = block
    return diagram


def state_system(system):
    """The system holding the continuous state of a block built by :func:`build_block`:
    the LeafSystem itself, or the symbolic implementation's ``<name>_law`` (its other
    systems hold only constant dummy states, module docstring)."""
    if isinstance(system, PythonLawSystem):
        return system
    return system.GetSubsystemByName(f"{system.block.name}_law")


def block_state(system, root_context) -> np.ndarray:
    """The block's state (``block.initial_state``'s size) in ``root_context``."""
    return (state_system(system).GetMyContextFromRoot(root_context)
            .get_continuous_state_vector().CopyToVector())


def block_state_rate(system, root_context) -> np.ndarray:
    """The block's state rate ``dynamics(x, ...)`` in ``root_context``."""
    held = state_system(system)
    return held.EvalTimeDerivatives(held.GetMyContextFromRoot(root_context)).CopyToVector()


def set_block_state(system, root_context, x) -> None:
    """Set the block's state (``block.initial_state``'s size) in ``root_context``."""
    state_system(system).GetMyMutableContextFromRoot(root_context).SetContinuousState(
        np.asarray(x, dtype=float))


def set_initial_state(system, root_context) -> None:
    """Put the block's ``initial_state`` into its part of ``root_context``."""
    if system.block.num_states:
        set_block_state(system, root_context, system.block.initial_state)


def default_context(system):
    """A context of the block ``system`` alone, holding its initial state."""
    context = system.CreateDefaultContext()
    set_initial_state(system, context)
    return context


def build_block(block: LawBlock, implementation: str):
    """``block`` as a LeafSystem (``"python"``) or as C++ symbolic systems (``"symbolic"``)."""
    require(implementation in IMPLEMENTATIONS, implementation)
    return build_python(block) if implementation == "python" else build_symbolic(block)
