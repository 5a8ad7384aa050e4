"""Store-level glue: rotor surface of an FE-like model, labels from energy diagnostics, summary keys."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from uqbrake.modes.labels import nodal_counts
from uqbrake.analysis.occurrence import (StudyRealisations, family_labels, fe_rotor_surface, occurrence_summary,
                                         track_studies)


def _fake_model(n_theta=16, radius=0.16):
    """Rotor nodes on two faces (z = 0, 0.03) of one rim, a pad node, a calliper node; 3 DOFs each."""
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    rim = [(radius * np.cos(t), radius * np.sin(t), z) for z in (0.0, 0.03) for t in th]
    coords = np.array(rim + [(0.12, 0.0, -0.01), (0.2, 0.0, 0.0)])
    comp = np.r_[np.zeros(2 * n_theta, int), 1, 3]
    free = np.arange(3 * len(coords))
    return SimpleNamespace(coords=coords, node_component=comp, free=free, observation_dofs=free[::1]), th


def test_fe_rotor_surface_keeps_axial_dofs_of_the_lower_face():
    model, th = _fake_model()
    surf = fe_rotor_surface(model)
    assert surf.obs_index.size == th.size
    np.testing.assert_array_equal(surf.obs_index, 3 * np.arange(th.size) + 2)  # z DOFs of face z = 0
    np.testing.assert_allclose(np.sort(np.mod(surf.theta, 2 * np.pi)), th, atol=1e-12)
    # a (3, n) shape on the observation DOFs: m = 3, circles unknown from one ring
    x = np.zeros(model.observation_dofs.size)
    x[surf.obs_index] = np.cos(3 * th)
    m, n = nodal_counts(x[surf.obs_index], surf)
    assert (m[0], n[0]) == (3, -1)


def _record(freqs, shapes, sigma, fractions):
    lam = np.asarray(sigma) + 2j * np.pi * np.asarray(freqs)
    return SimpleNamespace(eigenvalues=lam, mode_shapes=shapes, unstable=np.asarray(sigma) > 0,
                           diagnostics={"energy_groups": ["rotor_out_of_plane", "rotor_in_plane", "top_hat",
                                                          "inner_pad", "outer_pad", "calliper", "bracket"],
                                        "energy_fractions": fractions})


def test_labels_from_energy_diagnostics_and_summary_of_two_laws():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((12, 2)))
    fr = [[0.7, 0.1, 0, 0.1, 0.1, 0, 0], [0.1, 0, 0, 0.8, 0.1, 0, 0]]  # family 0 rotor, family 1 inner pad
    studies = []
    for law, k_unst in (("coulomb", 6), ("velocity", 3)):
        recs = [_record([1000.0, 2000.0], q, [1.0 if i < k_unst else -1.0, -1.0], fr) for i in range(10)]
        studies.append(StudyRealisations(law, Path("."), tuple(f"{law}:{i}" for i in range(10)), tuple(recs),
                                         ("mu",), np.arange(10.0)[:, None]))
    tr = track_studies(studies)
    assert tr.n_families == 2
    reals = {rid: rec for st in studies for rid, rec in zip(st.ids, st.records, strict=True)}
    labels = family_labels(tr, reals)
    assert (labels[0].component, labels[1].component) == ("R", "IP")
    assert labels[0].fraction == pytest.approx(0.7)
    stats, summary = occurrence_summary(tr, studies, labels=labels, measured_hz=[990.0], rtol=0.02)
    f0 = summary["families"][0]
    assert f0["p_unstable"] == {"coulomb": 0.6, "velocity": 0.3}
    assert f0["robust"] == {"0.5": False, "0.7": False} and f0["label"] == "R"
    assert f0["nearest_squeal_hz"] == 990.0 and f0["near_squeal"] is True
    f1 = summary["families"][1]
    assert f1["p_unstable"] == {"coulomb": 0.0, "velocity": 0.0} and f1["near_squeal"] is False
    assert f1["p_ci"]["coulomb"][0] == 0.0 and f1["p_ci"]["coulomb"][1] == pytest.approx(1 - 0.025 ** 0.1)
    with pytest.raises(ValueError, match="tracks one study at a time"):
        track_studies(studies, settings=tr.settings.__class__(strategy="continuation"))
    # a share 2.5e-8 above one (float32 round-off in a store) reads as 1; 1e-3 above one is refused
    for rec in reals.values():
        rec.diagnostics["energy_fractions"] = [[1.0 + 2.5e-8, 0, 0, 0, 0, 0, 0], fr[1]]
    assert family_labels(tr, reals)[0].fraction == 1.0
    for rec in reals.values():
        rec.diagnostics["energy_fractions"] = [[1.001, 0, 0, 0, 0, 0, 0], fr[1]]
    with pytest.raises(ValueError, match=r"fraction must lie in \[0, 1\], got 1.001"):
        family_labels(tr, reals)
