"""A SymbolicVectorSystem without state ends the process inside a diagram with continuous state.

Run: ``python docs/repro_symbolic_vector_system_without_state.py``.  Each case runs in its
own interpreter (a subprocess), because the failing ones end it; the script prints each
case's exit code, its output and the last line of its error stream.  See
``docs/symbolic_vector_system_without_state.md``.

The diagram of every case: ConstantVectorSource(1) -> y = 2 u -> Integrator, where
``y = 2 u`` is a SymbolicVectorSystem, with no state ("stateless") or with one constant
dummy state z, z' = 0, that no output reads ("workaround", what
``drake_mm.common.law_blocks.build_symbolic`` does for a stateless block).
"""

import subprocess
import sys

CASES = {
    "stateless_derivatives": "EvalTimeDerivatives of the diagram (stateless gain)",
    "stateless_simulate": "Simulator.AdvanceTo(1) (stateless gain)",
    "stateless_except_exception": "the same, inside try/except Exception",
    "stateless_except_base": "the same, inside try/except BaseException",
    "stateless_no_integrator": "stateless gain, diagram without continuous state, simulated",
    "workaround_simulate": "gain with one constant dummy state, Simulator.AdvanceTo(1)",
}


def build(with_dummy_state: bool, with_integrator: bool = True):
    from pydrake.symbolic import MakeVectorVariable
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import (
        ConstantVectorSource,
        Integrator,
        SymbolicVectorSystem,
    )

    u = MakeVectorVariable(1, "u")
    if with_dummy_state:
        z = MakeVectorVariable(1, "z")
        gain = SymbolicVectorSystem(state=z, input=u, dynamics=[0.0 * z[0]], output=[2 * u[0]])
    else:
        gain = SymbolicVectorSystem(input=u, output=[2 * u[0]])
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource([1.0]))
    b.AddNamedSystem("gain", gain)
    b.Connect(src.get_output_port(), gain.get_input_port())
    if with_integrator:
        integ = b.AddNamedSystem("integrator", Integrator(1))
        b.Connect(gain.get_output_port(), integ.get_input_port())
    else:
        b.ExportOutput(gain.get_output_port(), "y")
    return b.Build(), gain


def run_case(name: str) -> None:
    from pydrake.systems.analysis import Simulator

    if name == "stateless_derivatives":
        diagram, _ = build(with_dummy_state=False)
        print("derivatives:", diagram.EvalTimeDerivatives(diagram.CreateDefaultContext())
              .CopyToVector(), flush=True)
    elif name == "stateless_simulate":
        diagram, _ = build(with_dummy_state=False)
        Simulator(diagram).AdvanceTo(1.0)
    elif name == "stateless_except_exception":
        diagram, _ = build(with_dummy_state=False)
        try:
            Simulator(diagram).AdvanceTo(1.0)
        except Exception as e:  # noqa: BLE001  (what a caller would write)
            print("caught by except Exception:", type(e).__name__, flush=True)
        print("not reached", flush=True)
    elif name == "stateless_except_base":
        diagram, _ = build(with_dummy_state=False)
        try:
            Simulator(diagram).AdvanceTo(1.0)
        except BaseException as e:  # noqa: BLE001
            print("caught by except BaseException:", type(e).__name__, flush=True)
    elif name == "stateless_no_integrator":
        diagram, _ = build(with_dummy_state=False, with_integrator=False)
        sim = Simulator(diagram)
        sim.AdvanceTo(1.0)
        print("y =", diagram.GetOutputPort("y").Eval(sim.get_context()), flush=True)
    elif name == "workaround_simulate":
        diagram, _ = build(with_dummy_state=True)
        ctx = diagram.CreateDefaultContext()
        print("derivatives [z, integrator]:", diagram.EvalTimeDerivatives(ctx).CopyToVector(),
              flush=True)
        sim = Simulator(diagram, ctx)
        sim.AdvanceTo(1.0)
        print("state [z, integrator] at t = 1:",
              ctx.get_continuous_state_vector().CopyToVector(), "(expected [0, 2])", flush=True)
    print("exit normally", flush=True)


def main() -> None:
    from importlib.metadata import version

    print(f"drake {version('drake')}, python {sys.version.split()[0]}\n")
    for name, what in CASES.items():
        r = subprocess.run([sys.executable, __file__, name], capture_output=True, text=True,
                           check=False)  # the failing cases exit with code 1
        err = r.stderr.strip().splitlines()
        print(f"== {name}: {what}")
        print(f"   exit code {r.returncode}")
        for line in r.stdout.strip().splitlines():
            print(f"   stdout: {line}")
        if err:
            print(f"   stderr: {err[-1]}")
        print()


if __name__ == "__main__":
    if len(sys.argv) > 1:
        run_case(sys.argv[1])
    else:
        main()
