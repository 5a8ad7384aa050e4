"""The charts leave the caller's process alone: drawn on matplotlib Figures (no pyplot), they keep
whatever backend the caller chose and write the same PNG bytes under any backend."""

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import sys
    from pathlib import Path

    import matplotlib
    matplotlib.use(sys.argv[2])  # the caller's choice, which the library must keep
    import numpy as np
    import pandas as pd

    from uqbrake.analysis.validation import FamilyValidation, ValidationResult
    from uqbrake.calibration.report import plot_errors
    from uqbrake.report import plot_convergence, plot_occurrence, plot_sobol_bars
    from uqbrake.stats.sensitivity import SobolResult

    out = Path(sys.argv[1])
    sob = SobolResult(("a", "b"), [[0.6], [0.3]], [[0.7], [0.35]], [[0.05], [0.02]], [[0.04], [0.03]],
                      ("family 0 (law)",), "pce")
    plot_sobol_bars(sob, out, prefix="sobol")
    fam = FamilyValidation(family=3, freq_hz_median=1234.0, n_present_train=40, n_present_mc=90, q2=0.9,
                           q2_method="loo", p_surrogate=0.31, p_surrogate_ci=(0.28, 0.34), p_mc=0.3,
                           p_mc_ci=(0.25, 0.35), sizes=(10, 20, 40), p_by_size=(0.4, 0.35, 0.31),
                           ci_by_size=((0.3, 0.5), (0.3, 0.4), (0.28, 0.34)))
    res = ValidationResult(law="law", surrogate="pce", train_store="t", mc_store="m", n_train=40, n_mc=100,
                           confidence=0.95, families=(fam,))
    plot_convergence([res], out / "convergence")
    stats = pd.DataFrame({"law": ["law", "law"], "family": [0, 1], "p_unstable": [0.3, 0.8],
                          "p_lo": [0.2, 0.7], "p_hi": [0.4, 0.9], "freq_hz_q50": [1000.0, 2000.0]})
    plot_occurrence(stats, labels={0: "(2,0) R"}, measured_hz=[1500.0], path=out / "occurrence")
    modes = [{"label": f"m{i}", "component": None, "measured_hz": 1000.0 * (i + 1), "sigma_hz": 0.5,
              "before_pct": 1.0 - i, "calibrated_pct": 0.1 * i, "final_pct": 0.01,
              "before_hz": 1010.0 * (i + 1), "calibrated_hz": 1000.5 * (i + 1), "final_hz": 1000.1 * (i + 1),
              "heldout_final_pct": 0.02} for i in range(3)]
    plot_errors({"modes": modes, "text": "test"}, out / "errors.png")
    assert matplotlib.get_backend().lower() == sys.argv[2].lower(), matplotlib.get_backend()
    assert "matplotlib.pyplot" not in sys.modules, "a chart imported pyplot"
""")

PNGS = ("sobol_family_0__law_.png", "convergence.png", "occurrence.png", "errors.png")


def _draw(folder, backend):
    subprocess.run([sys.executable, "-c", SCRIPT, str(folder), backend], check=True, capture_output=True,
                   text=True, timeout=300)
    return {name: (folder / name).read_bytes() for name in PNGS}


def test_charts_keep_the_backend_and_their_bytes(tmp_path):
    # "pdf" and "svg" are non-interactive backends whose own canvas cannot write PNG: the
    # figures must still come out of Agg, byte for byte as under "agg"
    agg = _draw(tmp_path / "agg", "agg")
    assert all(b[:8] == b"\x89PNG\r\n\x1a\n" for b in agg.values())
    assert _draw(tmp_path / "pdf", "pdf") == agg
    for name in ("sobol_family_0__law_.svg", "convergence.svg", "occurrence.svg"):
        assert (tmp_path / "agg" / name).read_text().count("<path") > 5
