"""Measured modes: the paper's Table 1 file, CSV and UFF round trips, point mapping."""

from pathlib import Path

import numpy as np
import pytest

from uqbrake.calibration import (
    MeasuredModes, map_points, read_measured, read_measured_csv, read_measured_uff, write_measured_csv,
    write_measured_uff,
)

TABLE1 = Path(__file__).resolve().parents[1] / "uqbrake" / "data" / "measured" / "paper_table1_modes.csv"


def test_table1_reads_and_its_numbers():
    m = read_measured_csv(TABLE1)
    assert m.n_modes == 12 and m.labels[0] == "(2,0)" and m.labels[-1] == "(9,0)"
    pred = np.array([float(v) for v in m.extra["predicted_hz"]])
    diff = 100 * (pred - m.freq_hz) / m.freq_hz
    # the file's computed column is what the frequencies say (to its 2 decimals)
    np.testing.assert_allclose([float(v) for v in m.extra["difference_pct"]], diff, atol=0.005)
    # (9,0): printed 4.14 %, the frequencies give 3.00 %
    assert float(m.extra["difference_pct_printed"][-1]) == 4.14
    assert round(diff[-1], 2) == 3.00 and "3.00" in m.extra["note"][-1]
    # every other printed difference is within one unit of its last digit
    printed = np.array([float(v) for v in m.extra["difference_pct_printed"]])
    assert np.all(np.abs(printed - diff)[:-1] <= 0.01)
    # the README's figures: mean |difference| 2.75 %, mean MAC 84.3 %
    assert round(np.mean(np.abs(diff)), 2) == 2.75
    assert round(np.mean([float(v) for v in m.extra["mac_pct"]]), 1) == 84.3
    np.testing.assert_allclose(m.damping_ratio[:2], [0.0127, 0.0223])
    assert m.sigma_hz is None


def test_csv_round_trip(tmp_path):
    m = MeasuredModes(labels=("(2,0)", "(3,0)"), freq_hz=[1000.123456789, 2000.5], sigma_hz=[1.5, 2.25],
                      damping_ratio=[0.01, 0.002], components=("cos", "sin"))
    back = read_measured(write_measured_csv(m, tmp_path / "m.csv"))
    assert back.labels == m.labels and back.components == m.components
    np.testing.assert_array_equal(back.freq_hz, m.freq_hz)
    np.testing.assert_array_equal(back.sigma_hz, m.sigma_hz)
    np.testing.assert_array_equal(back.damping_ratio, m.damping_ratio)


def test_uff_round_trip(tmp_path):
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.2, 0.2, size=(9, 3))
    shapes = rng.standard_normal((9, 4))
    m = MeasuredModes(labels=("(2,0)", "(2,0)", "(3,0)", "(0,1)"), freq_hz=[1001.5, 1010.25, 1990.0, 4000.75],
                      sigma_hz=[0.5, 0.5, 1.0, 2.0], damping_ratio=[0.01, 0.011, 0.004, 0.0005],
                      components=("cos", "sin", "cos", "cos"), shapes=shapes, points=pts,
                      point_ids=tuple(range(101, 110)))
    path = write_measured_uff(m, tmp_path / "m.uff")
    back = read_measured(path)
    assert back.labels == m.labels and back.components == m.components and back.point_ids == m.point_ids
    # UFF 55/15 store about 6 significant digits
    np.testing.assert_allclose(back.freq_hz, m.freq_hz, rtol=1e-5)
    np.testing.assert_allclose(back.damping_ratio, m.damping_ratio, rtol=1e-5)
    np.testing.assert_array_equal(back.sigma_hz, m.sigma_hz)
    np.testing.assert_allclose(back.points, pts, atol=1e-5)
    np.testing.assert_allclose(back.shapes, shapes, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(back.directions, np.tile([0.0, 0.0, 1.0], (9, 1)))


def test_uff_without_normal_modes_is_an_error(tmp_path):
    import pyuff

    path = tmp_path / "f.uff"
    uff = pyuff.UFF(str(path))
    uff.write_sets(pyuff.prepare_15(node_nums=np.array([1, 2]), def_cs=np.zeros(2, int), disp_cs=np.zeros(2, int),
                                    color=np.ones(2, int), x=np.zeros(2), y=np.zeros(2), z=np.zeros(2)), mode="add")
    with pytest.raises(ValueError, match="no dataset 55"):
        read_measured_uff(path)


def test_map_points_nearest_within_tolerance():
    model = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    meas = np.array([[1.0004, 0, 0], [5.0, 0, 0], [0.0, 0.0003, 0]])
    pm = map_points(meas, model, tol=1e-3)
    assert dict(zip(pm.measured_index.tolist(), pm.model_index.tolist(), strict=True)) == {0: 1, 2: 0}
    assert pm.unmatched == (1,)
    np.testing.assert_allclose(sorted(pm.distance), [3e-4, 4e-4])


def test_bad_inputs_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="2 labels for 3"):
        MeasuredModes(labels=("a", "b"), freq_hz=[1.0, 2.0, 3.0])
    p = tmp_path / "bad.csv"
    p.write_text('label,freq\n"(2,0)",100\n')
    with pytest.raises(ValueError, match=r"missing columns \['frequency_hz'\]"):
        read_measured_csv(p)
    p.write_text("label,frequency_hz\n(2,0),100\n")
    with pytest.raises(ValueError, match="labels holding commas must be quoted"):
        read_measured_csv(p)
    with pytest.raises(ValueError, match="unknown measured-data suffix"):
        read_measured(tmp_path / "x.txt")
