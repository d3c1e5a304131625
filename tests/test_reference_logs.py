"""Every packaged scenario's log equals the one saved before the modules moved.

``tests/data/reference_logs.npz`` holds the first 10 s of the log of each packaged
scenario (the paper's four, the other shipped ones, the Cyton7 ones), written by the
package at commit d98b496, before the scenario was resolved once, the folders were
reorganised and the blocks stopped checking their parameters
(``tests/data/make_reference_logs.py`` says how).  The same runs today must log the
same arrays to 1e-9: the reorganisation changed no result.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "data"))

from make_reference_logs import NAMES, run_log  # noqa: E402

REFERENCE = np.load(HERE / "data" / "reference_logs.npz")


def _saved(name):
    prefix = f"{name}/"
    return {k[len(prefix):]: REFERENCE[k] for k in REFERENCE.files if k.startswith(prefix)}


def test_the_reference_holds_every_packaged_scenario():
    from drake_mm.scenarios import SCENARIOS_DIR

    shipped = sorted(str(p.relative_to(SCENARIOS_DIR).with_suffix(""))
                     for p in SCENARIOS_DIR.rglob("*.yaml") if "sweeps" not in p.parts)
    assert sorted(NAMES) == shipped
    assert all(_saved(name) for name in NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_the_log_equals_the_one_saved_before_the_move(name):
    saved = _saved(name)
    log = run_log(name, float(saved["t"][-1]))
    assert sorted(log) == sorted(saved)
    for key, ref in saved.items():
        now = np.asarray(log[key])
        assert now.shape == ref.shape, key
        if ref.dtype.kind == "f":
            assert np.array_equal(np.isnan(now), np.isnan(ref)), key
            np.testing.assert_allclose(np.nan_to_num(now), np.nan_to_num(ref), rtol=0,
                                       atol=1e-9, err_msg=f"{name}: {key}")
        else:
            assert np.array_equal(now, ref), key
