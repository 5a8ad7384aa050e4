"""Study specs of the matrices oracle for tests: the exported brake's five files, and small hand-made ones."""

import numpy as np

#: the smallest mesh the geometry allows (n_theta >= 8), velocity friction for a non-zero C_f
SMALL = {"mesh.level": "coarse", "mesh.coarse.n_theta": "8", "mesh.coarse.h_radial": "0.1",
         "mesh.coarse.h_axial": "0.05", "friction.law": "velocity"}

EXPORT_STUDY = """
[study]
name = "export"
seed = 0
n = 2
[design]
method = "mc"
[band]
fmin_hz = 800.0
fmax_hz = 1800.0
[oracle]
name = "matrices"
dir = "."
method = "full"
M = [{ file = "MFILE" }]
K = [{ file = "KFILE" }, { file = "KFFILE", scale = "f" }]
C = [{ file = "CFFILE" }, { file = "CFILE" }]
[parameters.f]
dist = "uniform"
low = 0.9
high = 1.1
"""

#: the export's matrices in the order export_study takes their file names
EXPORT_ORDER = ("M", "K", "K_f", "C_f", "C")


def export_study(folder, names):
    """The parsed study of an exported brake's M, K, K_f (scaled by ``f``), C_f, C files ``names`` in ``folder``."""
    from uqbrake.study.spec import parse_spec

    text = EXPORT_STUDY
    for key, name in zip(("MFILE", "KFILE", "KFFILE", "CFFILE", "CFILE"), names, strict=True):
        text = text.replace(key, name)
    return parse_spec(text, source=str(folder / "s.toml"), base_dir=folder)


def assert_same_eigenvalues(a, b):
    """Two realisation results of the same model from differently written files: same eigenvalues
    (to the shift-invert Arnoldi's convergence, not bit for bit) and the same unstable flags."""
    assert 3 <= len(a.eigenvalues) == len(b.eigenvalues)
    la, lb = np.sort_complex(a.eigenvalues), np.sort_complex(b.eigenvalues)
    assert np.all(np.abs(lb - la) <= 1e-8 * np.abs(la))
    assert np.array_equal(a.unstable[np.argsort(a.eigenvalues)], b.unstable[np.argsort(b.eigenvalues)])


def matrices_study_toml(name: str, *, M: str = "M.mtx", K: str = "K.mtx", scale: str = "W", n: int = 3,
                        extra: str = "", low: float = 1.0, high: float = 1.1, K_fixed: str | None = None,
                        seed: int = 0) -> str:
    """A small study spec text: ``M``, ``K`` scaled by ``scale`` (uniform on [low, high]) plus the
    unscaled ``K_fixed`` file when given, dense CEA; ``extra`` lines go into ``[oracle]``."""
    fixed = "" if K_fixed is None else f', {{ file = "{K_fixed}" }}'

    return f"""
[study]
name = "{name}"
seed = {seed}
n = {n}
[design]
method = "mc"
[oracle]
name = "matrices"
dir = "."
method = "dense"
M = [{{ file = "{M}" }}]
K = [{{ file = "{K}", scale = "{scale}" }}{fixed}]
{extra}
[parameters.{scale}]
dist = "uniform"
low = {low}
high = {high}
"""
