"""Direct Monte Carlo statistics of tracked mode families.

Per family and friction law: the occurrence of instability :math:`\\hat p = k/n` (``k`` realisations
in which the family is unstable out of ``n`` realisations of that law; a family absent from a
realisation counts as stable there, since its mode left the band or never formed), its binomial
confidence interval, and the mean and quantiles of its frequency [Hz] and real part [1/s] over the
realisations where it is present. A family is *robustly unstable* (Zhang et al., after the paper's
Figure 5) when its occurrence exceeds a threshold under *every* friction law compared: 0.5 in the
paper, 0.7 in Zhang et al.

The occurrence and its interval (Clopper–Pearson by default, or Wilson) are computed by
:func:`uqbrake.stats.probability.count_probability`, the one implementation of the binomial
intervals; this module only counts.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from uqbrake.inputs.csvfile import read_csv_table
from uqbrake.resources import data_path
from uqbrake.stats.probability import count_probability

__all__ = [
    "family_statistics",
    "robust_flags",
    "nearest_squeal",
    "SquealMatch",
    "load_measured_squeal",
    "MEASURED_SQUEAL_CSV",
    "ROBUST_THRESHOLDS",
]

#: Robustness thresholds: the paper's 50 % and Zhang et al.'s 70 %.
ROBUST_THRESHOLDS = MappingProxyType({"paper": 0.5, "zhang": 0.7})

#: The paper's brake-dynamometer squeal frequencies (see ``uqbrake/data/measured/README.md``).
MEASURED_SQUEAL_CSV = data_path("measured/paper_dyno_squeal.csv")


def family_statistics(
    rows,
    *,
    law=None,
    n_realisations=None,
    quantiles: Sequence[float] = (0.05, 0.5, 0.95),
    confidence: float = 0.95,
    method: str = "clopper-pearson",
):
    """Occurrence of instability and frequency / real-part statistics per family and law.

    Parameters
    ----------
    rows : pandas.DataFrame
        One row per realisation and family (:func:`uqbrake.modes.tracking.family_rows`): at least
        ``realisation, family, frequency_hz, real_part, unstable``.
    law : mapping or str, optional
        Friction law of each realisation (``{realisation: law}``), or one name for all; default
        ``"all"``. A column ``law`` in ``rows`` is used when present and ``law`` is ``None``.
    n_realisations : int or mapping, optional
        Realisations per law (default: the distinct realisations of that law in ``rows``). Give it
        when some realisations have no family at all.
    quantiles : sequence of float
        Probabilities of the reported quantiles (columns ``freq_hz_q05`` ... ``real_q95``).
    confidence : float
    method : {"clopper-pearson", "wilson"}
        Binomial interval (:func:`uqbrake.stats.probability.binomial_interval`).

    Returns
    -------
    pandas.DataFrame
        One row per (law, family): ``law, family, n, n_present, k_unstable, p_unstable, p_lo, p_hi,
        freq_hz_mean, freq_hz_q.., real_mean, real_q..`` (frequency [Hz], real part [1/s]);
        ``freq_hz_unstable_median`` is the median frequency over the unstable realisations (nan if none).
    """
    import pandas as pd

    df = rows.copy()
    if law is None:
        if "law" not in df.columns:
            df["law"] = "all"
    elif isinstance(law, str):
        df["law"] = law
    else:
        df["law"] = df["realisation"].map(dict(law))
        if df["law"].isna().any():
            missing = df.loc[df["law"].isna(), "realisation"].unique()[:5].tolist()
            raise ValueError(f"no friction law given for realisations {missing}")
    qs = [float(q) for q in quantiles]
    if any(not (0 <= q <= 1) for q in qs):
        raise ValueError(f"quantiles must lie in [0, 1], got {qs}")
    out = []
    for lw, sub in df.groupby("law", sort=True):
        if n_realisations is None:
            n = int(sub["realisation"].nunique())
        elif isinstance(n_realisations, Mapping):
            n = int(n_realisations[lw])
        else:
            n = int(n_realisations)
        for fam, g in sub.groupby("family", sort=True):
            real = g["realisation"].to_numpy()
            if np.unique(real).size != real.size:
                raise ValueError(f"family {fam} has several rows per realisation; pass family_rows(), not modes")
            if len(g) > n:
                raise ValueError(f"family {fam} of law {lw!r} is present in {len(g)} realisations but n = {n}")
            f = g["frequency_hz"].to_numpy(dtype=float)
            r = g["real_part"].to_numpy(dtype=float)
            u = g["unstable"].to_numpy().astype(bool)
            k = int(u.sum())
            est = count_probability(k, n, confidence=confidence, method=method)
            rec = {"law": lw, "family": int(fam), "n": n, "n_present": int(len(g)), "k_unstable": k,
                   "p_unstable": float(est.p[0]), "p_lo": float(est.low[0]), "p_hi": float(est.high[0]),
                   "freq_hz_mean": float(f.mean()), "real_mean": float(r.mean())}
            fq, rq = np.quantile(f, qs), np.quantile(r, qs)
            for q, a, b in zip(qs, fq, rq, strict=True):
                tag = f"q{round(100 * q):02d}"
                rec[f"freq_hz_{tag}"] = float(a)
                rec[f"real_{tag}"] = float(b)
            rec["freq_hz_unstable_median"] = float(np.median(f[u])) if k else float("nan")
            out.append(rec)
    return pd.DataFrame(out)


def robust_flags(statistics, threshold: float = 0.5, laws: Sequence[str] | None = None):
    """Robustly unstable families: occurrence above ``threshold`` under every law in ``laws``.

    Parameters
    ----------
    statistics : pandas.DataFrame
        :func:`family_statistics` output (columns ``law, family, p_unstable``).
    threshold : float in [0, 1)
        0.5 as in the paper, 0.7 as in Zhang et al. (:data:`ROBUST_THRESHOLDS`); strictly exceeded.
    laws : sequence of str, optional
        Laws compared (default: all in ``statistics``). A family missing under a law has
        occurrence 0 there.

    Returns
    -------
    pandas.Series of bool, indexed by family
    """
    if not (0 <= threshold < 1):
        raise ValueError(f"threshold must lie in [0, 1), got {threshold}")
    table = statistics.pivot_table(index="family", columns="law", values="p_unstable", aggfunc="first")
    laws = list(table.columns) if laws is None else list(laws)
    missing = [lw for lw in laws if lw not in table.columns]
    if missing:
        raise ValueError(f"laws {missing} are not in the statistics (it has {list(table.columns)})")
    p = table[laws].fillna(0.0)
    return (p > threshold).all(axis=1).rename(f"robust_{threshold:g}")


@dataclass(frozen=True)
class SquealMatch:
    """Nearest measured squeal frequency of a predicted frequency.

    Parameters
    ----------
    frequency_hz : float [Hz]
        The predicted frequency.
    nearest_hz : float [Hz]
        Nearest measured squeal frequency.
    distance_hz : float [Hz]
        ``frequency_hz - nearest_hz``.
    within : bool
        ``|distance_hz| <= tol_hz + rtol * nearest_hz``.
    """

    frequency_hz: float
    nearest_hz: float
    distance_hz: float
    within: bool

    def __post_init__(self):
        if not (np.isfinite(self.frequency_hz) and np.isfinite(self.nearest_hz)):
            raise ValueError(f"frequencies must be finite, got {self.frequency_hz}, {self.nearest_hz}")


def nearest_squeal(frequency_hz: float, measured_hz, *, rtol: float = 0.03, tol_hz: float = 0.0) -> SquealMatch:
    """Nearest measured squeal frequency and whether it lies within the declared tolerance.

    Parameters
    ----------
    frequency_hz : float [Hz]
    measured_hz : array_like of float [Hz]
        Measured squeal frequencies (e.g. :func:`load_measured_squeal`).
    rtol : float
        Relative part of the tolerance (default 3 %, a declared choice of the order of the
        frequency error of the paper's updated FE model against its modal test: Table 1 lists
        0.05 % to 7.92 %, median 2.37 %).
    tol_hz : float [Hz]
        Absolute part of the tolerance.
    """
    meas = np.asarray(measured_hz, float).reshape(-1)
    if meas.size == 0:
        raise ValueError("measured_hz is empty")
    if rtol < 0 or tol_hz < 0:
        raise ValueError(f"tolerances must be >= 0, got rtol = {rtol}, tol_hz = {tol_hz}")
    j = int(np.argmin(np.abs(meas - frequency_hz)))
    d = float(frequency_hz - meas[j])
    return SquealMatch(float(frequency_hz), float(meas[j]), d, bool(abs(d) <= tol_hz + rtol * meas[j]))


def load_measured_squeal(path=None) -> np.ndarray:
    """Measured squeal frequencies [Hz] from a CSV with a ``frequency_hz`` column (default: the paper's).

    ``#`` lines are comments; other columns are ignored.

    Raises
    ------
    uqbrake.inputs.csvfile.CSVInputError
        No such file, no rows, no ``frequency_hz`` column, or a value that is not a positive
        finite number (the message names the file, its line, counted from 1 with the header and
        comments, and the column).
    """
    path = Path(MEASURED_SQUEAL_CSV if path is None else path)
    table = read_csv_table(path, what="measured squeal frequencies (CSV with a frequency_hz column [Hz])")
    table.require("frequency_hz")
    return np.array(table.numbers("frequency_hz", positive=True))
