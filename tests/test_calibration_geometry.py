"""The FE brake's geometry as declared parameters: the spec a point makes, the design over the box,
and the direction the FE frequencies move (coarse mesh)."""

import numpy as np
import pytest

from oracle.fe import load_spec
from uqbrake.calibration.geometry import (
    VANE_MODULI, design_points, geometry_parameters, geometry_spec, labelled_modes,
)


@pytest.fixture(scope="module")
def spec():
    return load_spec(None, level="coarse")


def test_the_nominal_point_gives_back_the_nominal_brake(spec):
    params = geometry_parameters(spec)
    assert len(params) == 10
    same = geometry_spec(spec, {p.name: p.nominal for p in params})
    for k, v in spec.values.items():
        assert same[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k


def test_a_point_sets_the_dependent_quantities_consistently(spec):
    t = {"ring_outer_radius": 0.170, "ring_inner_radius": 0.100, "cheek_thickness": 0.007, "vane_height": 0.014,
         "hat_offset": 0.025, "iron_modulus": 100e9, "vane_stiffness_scale": 1.5}
    s = geometry_spec(spec, t)
    assert s["rotor.ring_thickness"] == pytest.approx(2 * 0.007 + 0.014)
    assert s["rotor.hat_height"] == pytest.approx(0.028 + 0.025)
    assert s["pads.outer_radius"] == pytest.approx(0.170 - (spec["rotor.outer_radius"] - spec["pads.outer_radius"]))
    assert s["pads.inner_radius"] == pytest.approx(0.100 + spec["pads.inner_radius"] - spec["rotor.ring_inner_radius"])
    for k in VANE_MODULI:
        key = f"rotor.ring_material.{k}"
        assert s[key] == pytest.approx(spec[key] * 100e9 / spec["rotor.hat_material.E"] * 1.5)
    with pytest.raises(KeyError, match="unknown geometry parameter"):
        geometry_spec(spec, {"ring_radius": 0.15})


def test_every_corner_of_the_box_is_a_brake_the_mesher_accepts(spec):
    from oracle.fe.geometry import check_order

    params = geometry_parameters(spec)
    rng = np.random.default_rng(0)
    for _ in range(64):
        corner = {p.name: (p.lower if rng.random() < 0.5 else p.upper) for p in params}
        check_order(geometry_spec(spec, corner))


def test_design_points_fill_the_box_seeded(spec):
    params = geometry_parameters(spec)
    a = design_points(params, 20, np.random.default_rng(3))
    b = design_points(params, 20, np.random.default_rng(3))
    assert a == b
    for p in params:
        v = np.array([pt[p.name] for pt in a])
        assert v.min() >= p.lower and v.max() <= p.upper
        # a Latin hypercube: one point in each of the 20 strata of the (log-)scaled range
        u = (np.log(v / p.lower) / np.log(p.upper / p.lower) if p.scale == "log"
             else (v - p.lower) / (p.upper - p.lower))
        assert sorted(np.floor(20 * u).astype(int)) == list(range(20))
    with pytest.raises(ValueError, match="at least one design point"):
        design_points(params, 0, np.random.default_rng(0))


@pytest.mark.slow
def test_a_thicker_ring_raises_the_rotor_bending_modes(spec):
    """Plate bending frequencies grow with thickness: every (m,0) mode m=2..5 of the first kind rises,
    the short-wavelength ones most (the (2,0) mode also bends the hat, which did not change)."""
    from uqbrake.calibration.surrogate_model import target_frequencies

    targets = [(f"({m},0)", 0) for m in range(2, 6)]
    base = labelled_modes(spec, n_modes=50, fmax_hz=6000.0)
    thick = labelled_modes(geometry_spec(spec, {"vane_height": 0.016}), n_modes=50, fmax_hz=6000.0)
    f0 = target_frequencies(base["labels"], base["freq_hz"], targets)
    f1 = target_frequencies(thick["labels"], thick["freq_hz"], targets)
    assert np.all(np.isfinite(f0)) and np.all(np.isfinite(f1))
    rise = f1 / f0 - 1.0
    assert np.all(rise > 0.002) and rise[-1] > 0.02 and rise[-1] > rise[0], rise


def test_the_calibrated_brake_document_loads_as_the_calibrated_spec(tmp_path):
    from oracle.fe.spec import default_spec_path
    from uqbrake.calibration.geometry import brake_toml, calibrated_values

    spec = load_spec(None)
    t = {"ring_outer_radius": 0.1655, "vane_height": 0.0134, "hat_offset": 0.027, "iron_modulus": 1.22e11,
         "vane_stiffness_scale": 1.3, "E_z": 2.5e9, "clamp_radius": 0.075}
    values = calibrated_values(spec, t)
    assert "rotor.ring_inner_radius" not in values  # unchanged quantities are left as written
    path = tmp_path / "calibrated.toml"
    path.write_text(brake_toml(default_spec_path().read_text(), values))
    got, want = load_spec(path), geometry_spec(spec, t)
    for k, v in want.values.items():
        assert got[k] == pytest.approx(v, rel=1e-5, abs=1e-12), k
    with pytest.raises(KeyError, match=r"\['rotor.no_such_length'\] are not set"):
        brake_toml(default_spec_path().read_text(), {"rotor.no_such_length": 0.1})
    with pytest.raises(ValueError, match="expected a length or a modulus"):
        brake_toml(default_spec_path().read_text(), {"rotor.hat_material.nu": 0.3})
