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
from pydrake.symbolic import DecomposeAffineExpressions, Expression, MakeVectorVariable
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
    """

    name: str
    inputs: dict
    outputs: dict
    initial_state: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    dynamics: Callable | None = None
    check_inputs: bool = True
    infinite_allowed: tuple = ()

    def __post_init__(self):
        self.initial_state = np.asarray(self.initial_state, dtype=float).reshape(-1)
        require((self.dynamics is None) == (self.initial_state.size == 0), self.name)
        for out in self.outputs.values():
            require(set(out.reads) <= set(self.inputs), (self.name, out.reads))
        require(set(self.infinite_allowed) <= set(self.inputs), self.infinite_allowed)

    @property
    def num_states(self) -> int:
        return int(self.initial_state.size)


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
            deps = {self._in[r].ticket() for r in out.reads}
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

    def _make_calc(self, out: Output):
        def calc(context, output: BasicVector):
            u = self._eval(context, out.reads)
            output.SetFromVector(np.asarray(out.fn(self._state(context), **u), dtype=float))
        return calc



class StatefulPythonLawSystem(PythonLawSystem):
    """A :class:`PythonLawSystem` with continuous state: its dynamics run in Python.

    (A stateless block has no ``DoCalcTimeDerivatives`` at all, so the integrator does
    not call into Python for it at every step.)
    """

    def DoCalcTimeDerivatives(self, context, derivatives):
        u = self._eval(context, self.block.inputs)
        x_dot = self.block.dynamics(self._state(context), **u)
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


def _used(names, u, expressions) -> list:
    """The inputs among ``names`` whose variables appear in ``expressions``."""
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


def build_symbolic(block: LawBlock):
    """The C++ implementation of ``block``: SymbolicVectorSystems of its expressions.

    A stateful block is one ``SymbolicVectorSystem`` (named ``<name>_law``) holding the
    state and every output.  A stateless block has one per group of outputs
    (:attr:`Output.group`; by default one per output port, named after it), so that an
    output is evaluated only when it (or its group) is read.  A system's input stacks
    only the inputs its expressions use (an unused input would make Drake evaluate it,
    and see a feedthrough that is not there).  Returns a Diagram named ``block.name``
    with the block's ports.
    """
    from pydrake.systems.primitives import Demultiplexer, PassThrough

    u = {name: MakeVectorVariable(n, name) for name, n in block.inputs.items()}
    builder = DiagramBuilder()
    exported = set()
    ports = {}  # output name -> the port that gives it

    def feed(system, names):
        """Connect the inputs ``names`` (stacked in this order) to ``system``'s input."""
        sizes = [block.inputs[n] for n in names]
        if len(names) == 1:
            ports = [system.get_input_port()]
        else:
            mux = builder.AddNamedSystem(f"{system.get_name()}_inputs", Multiplexer(sizes))
            builder.Connect(mux.get_output_port(), system.get_input_port())
            ports = [mux.get_input_port(k) for k in range(len(names))]
        for name, port in zip(names, ports):
            if name in exported:
                builder.ConnectInput(name, port)
            else:
                builder.ExportInput(port, name)
                exported.add(name)

    def add(system_name, x, dynamics, outputs):
        """One system for ``outputs`` (name -> expressions); exports them.  An affine law
        becomes an AffineSystem (its matrices read off the expressions), any other a
        SymbolicVectorSystem."""
        flat = [e for exprs in outputs.values() for e in exprs]
        names = _used(list(block.inputs), u, dynamics + flat)
        stacked = np.concatenate([u[n] for n in names]) if names else np.zeros(0, object)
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
            ports[next(iter(outputs))] = system.get_output_port()
            return
        demux = builder.AddNamedSystem(f"{system_name}_outputs",
                                       Demultiplexer([len(e) for e in outputs.values()]))
        builder.Connect(system.get_output_port(), demux.get_input_port())
        for k, name in enumerate(outputs):
            ports[name] = demux.get_output_port(k)

    def expressions(name, out, x):
        return _expressions(_trace(out.fn, x, **{r: u[r] for r in out.reads}), out.size,
                            f"{block.name}.{name}")

    if block.num_states:
        n = block.num_states
        x = MakeVectorVariable(n, "x")
        dynamics = _expressions(_trace(block.dynamics, x, **u), n, f"{block.name} dynamics")
        add(f"{block.name}_law", x, dynamics,
            {name: expressions(name, out, x) for name, out in block.outputs.items()})
    else:
        groups = {}
        for name, out in block.outputs.items():
            groups.setdefault(out.group or name, {})[name] = expressions(name, out, np.zeros(0))
        for group, outputs in groups.items():
            add(group, np.zeros(0, object), [], outputs)
    for name in block.outputs:  # in the block's port order
        builder.ExportOutput(ports[name], name)
    for name in block.inputs:  # an input no law reads is still a port of the block
        if name not in exported:
            sink = builder.AddNamedSystem(f"{name}_unused", PassThrough(block.inputs[name]))
            builder.ExportInput(sink.get_input_port(), name)
    diagram = builder.Build()
    diagram.set_name(block.name)
    diagram.block = block
    return diagram


def set_initial_state(system, root_context) -> None:
    """Put the block's ``initial_state`` into its part of ``root_context``."""
    if system.block.num_states:
        system.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            system.block.initial_state)


def default_context(system):
    """A context of the block ``system`` alone, holding its initial state."""
    context = system.CreateDefaultContext()
    set_initial_state(system, context)
    return context


def build_block(block: LawBlock, implementation: str):
    """``block`` as a LeafSystem (``"python"``) or as C++ symbolic systems (``"symbolic"``)."""
    require(implementation in IMPLEMENTATIONS, implementation)
    return build_python(block) if implementation == "python" else build_symbolic(block)
