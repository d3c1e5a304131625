"""Faults: payload mid-run, parameter error, sensor noise, low grip, a late obstacle."""

import multiprocessing

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_mm.pipeline.faults import add_noise, seed_noise
from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate
from drake_mm.pipeline.resolve import resolve
from drake_mm.pipeline.station import build_station
from drake_mm.studies.fault_table import fault_scenario, table_metrics


def make_scenario(case, mode, duration=None):
    """The fault-table sweep's run of ``case`` (drake_mm/scenarios/sweeps/fault_table.yaml)."""
    return fault_scenario(case, mode, duration=duration)


def run(sc):
    prepared = prepare_run(sc)
    context, wall, error = simulate(prepared, progress=False)
    assert error is None, error
    return collect_log(prepared, context), prepared.station, context


def test_payload_changes_the_plant_mass_at_its_times():
    sc = make_scenario("payload +10 kg at 20-40 s", "adaptive", duration=45.0)
    station = build_station(resolve(sc))
    body = station.robot.indices.platform_body
    plant = station.robot.plant
    assert [round(t, 6) for t, _, _ in station.events] == [20.0, 40.0]
    context = station.diagram.CreateDefaultContext()
    plant_ctx = plant.GetMyContextFromRoot(context)
    m0 = body.get_mass(plant_ctx)
    station.events[0][1](context)
    assert body.get_mass(plant_ctx) == pytest.approx(m0 + 10.0)
    # The load sits 0.30 m above the reference point: the centre of mass moves up.
    com = body.CalcCenterOfMassInBodyFrame(plant_ctx)
    assert com[2] == pytest.approx((m0 * 0.194 + 10.0 * 0.30) / (m0 + 10.0), abs=1e-3)
    station.events[1][1](context)
    assert body.get_mass(plant_ctx) == pytest.approx(m0)


def _table_row(job):
    case, mode = job
    sc = make_scenario(case, mode, duration=45.0)
    return table_metrics(run(sc)[0], sc)


@pytest.mark.parametrize("case", ["payload +10 kg at 20-40 s", "50 % parameter error"])
def test_adaptive_beats_fixed_on_velocity_error(case):
    modes = ("adaptive", "fixed")
    with multiprocessing.get_context("fork").Pool(2) as pool:  # one run per core
        rows = dict(zip(modes, pool.map(_table_row, [(case, m) for m in modes])))
    assert rows["adaptive"]["rms_v_tilde"] < rows["fixed"]["rms_v_tilde"], rows


@pytest.mark.parametrize("fraction", [0.5, 0.7])
def test_parameter_error_sets_the_initial_chi_hat(fraction):
    sc = make_scenario(f"{int(fraction * 100)} % parameter error", "fixed", duration=1.0)
    station = build_station(resolve(sc))
    chi = np.asarray(sc.chi_true)
    signs = np.asarray(sc.compensator.error_signs)
    np.testing.assert_allclose(station.chi_hat0, chi * (1 + fraction * signs))
    log, _, _ = run(sc)
    np.testing.assert_allclose(log["chi_hat"][-1], station.chi_hat0)   # fixed: held


def test_noise_is_gaussian_with_the_given_sigma_and_seeded():
    def sample(seed):
        builder = DiagramBuilder()
        src = builder.AddSystem(ConstantVectorSource([1.0, -2.0]))
        noisy, source = add_noise(builder, src.get_output_port(), [0.1, 0.5], 0.01, "x")
        log = LogVectorOutput(noisy, builder, 0.01)
        diagram = builder.Build()
        sim = Simulator(diagram)
        seed_noise([source], sim.get_mutable_context(), seed)
        sim.AdvanceTo(100.0)
        return log.FindLog(sim.get_context()).data().T

    a, b, c = sample(3), sample(3), sample(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_allclose(a.mean(axis=0), [1.0, -2.0], atol=0.02)
    np.testing.assert_allclose(a.std(axis=0), [0.1, 0.5], rtol=0.05)


def test_noise_reaches_the_controller_not_the_plant():
    sc = make_scenario("sensor noise", "adaptive", duration=5.0)
    noisy, _, _ = run(sc)
    clean_sc = make_scenario("trajectory_tracking", "adaptive", duration=5.0)
    clean, _, _ = run(clean_sc)
    # The controller's error signal carries the odometry noise (2 mm, 2 mrad).
    d = noisy["h_tilde"] - (noisy["h_d"] - noisy["h"])
    assert 0.5e-3 < np.std(d[20:, 0]) < 5e-3
    # Without noise the two agree to the controller's sampling.
    d0 = clean["h_tilde"] - (clean["h_d"] - clean["h"])
    assert np.std(d0[20:, 0]) < 0.5e-3


def test_low_grip_gives_more_slip():
    slips = {}
    for name in ("trajectory_tracking", "low lateral grip"):
        sc = make_scenario(name, "adaptive", duration=10.0)
        log, _, _ = run(sc)
        slips[name] = np.max(np.abs(log["slip"]))
    assert slips["low lateral grip"] > 10 * slips["trajectory_tracking"]


def test_obstacle_appearing_late_is_unseen_before():
    sc = make_scenario("obstacle appears late", "adaptive", duration=10.0)
    log, _, _ = run(sc)
    t, d = log["t"], log["d"]
    assert np.all(np.isinf(d[t < 3.9]))
    assert np.any(np.isfinite(d[t > 4.1]))


def test_fault_table_quiet_prints_the_table_and_no_progress(tmp_path):
    """``drake-mm fault-table -q`` on a two-run sweep: no per-run line, the table."""
    import subprocess
    import sys

    sweep = tmp_path / "small.yaml"
    sweep.write_text(
        "description: two runs\nbase: trajectory_tracking\n"
        "set:\n  - {field: duration, value: 0.5}\n"
        "cases:\n  - {name: trajectory_tracking}\n"
        "grid:\n  - {field: compensator.mode, values: [adaptive, none]}\n")
    args = [sys.executable, "-m", "drake_mm", "fault-table", "--sweep", str(sweep),
            "--out", str(tmp_path / "out"), "--workers", "1"]
    quiet = subprocess.run(args + ["-q"], capture_output=True, text=True, timeout=600)
    assert quiet.returncode == 0, quiet.stderr[-2000:]
    assert "[1/2]" not in quiet.stderr + quiet.stdout
    assert "| trajectory_tracking |" in quiet.stdout
    # Another duration is another sweep: refused into the same folder, nothing touched
    table = (tmp_path / "out" / "fault_table.md").read_text()
    other = subprocess.run(args + ["--duration", "0.4"], capture_output=True, text=True,
                           timeout=600)
    assert other.returncode == 2 and "--force" in other.stderr
    assert (tmp_path / "out" / "fault_table.md").read_text() == table
    # ... and with --force the old files are moved aside first
    loud = subprocess.run(args + ["--duration", "0.4", "--force"], capture_output=True,
                          text=True, timeout=600)
    assert loud.returncode == 0, loud.stderr[-2000:]
    assert "[1/2]" in loud.stderr + loud.stdout
    (aside,) = (tmp_path / "out").glob("replaced-*")
    assert (aside / "fault_table.md").read_text() == table
