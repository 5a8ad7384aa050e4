"""Measured modes: the record, CSV and UFF (datasets 15 and 55) readers and writers, point mapping.

CSV columns (one row per mode; extra columns are kept in ``extra``):

- ``label`` (required): mode label, e.g. ``(2,0)``;
- ``frequency_hz`` (required) [Hz];
- ``sigma_hz`` [Hz]: stated standard deviation of the frequency (measurement noise);
- ``damping_ratio`` [-] or ``damping_pct`` [%];
- ``component``: dominant component or family of the mode.

UFF: one dataset 15 (node coordinates) and one dataset 55 per mode (analysis type 2, normal mode:
frequency, modal viscous damping ratio, responses r1..r3 at the nodes), read and written with
pyuff. Labels, components and sigmas travel in the dataset-55 ID lines (``id4``: ``label=...;
component=...; sigma_hz=...``). Dataset 58 (functions, FRFs) is recognised but not used: identifying
modes from FRFs is not done here.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from uqbrake.inputs.csvfile import CSVInputError, read_csv_table

__all__ = [
    "MeasuredModes",
    "read_measured_csv",
    "write_measured_csv",
    "read_measured_uff",
    "write_measured_uff",
    "read_measured",
    "map_points",
    "PointMap",
]


@dataclass(frozen=True)
class MeasuredModes:
    """Measured modal data.

    Parameters
    ----------
    labels : tuple of str, length n
    freq_hz : ndarray of float, shape (n,) [Hz]
    sigma_hz : ndarray of float, shape (n,) [Hz], optional
        Stated standard deviation of each frequency.
    damping_ratio : ndarray of float, shape (n,) [-], optional
    components : tuple of str, optional
    shapes : ndarray, shape (n_points, n), optional
        Displacement along ``directions`` at ``points`` (any scale per mode).
    points : ndarray, shape (n_points, 3) [m], optional
    directions : ndarray, shape (n_points, 3), optional
        Unit direction of each measured response (default +z).
    point_ids : tuple of int, optional
    extra : dict of str -> tuple, optional
        Other CSV columns, as strings.
    source : str
    """

    labels: tuple
    freq_hz: np.ndarray
    sigma_hz: np.ndarray | None = None
    damping_ratio: np.ndarray | None = None
    components: tuple | None = None
    shapes: np.ndarray | None = None
    points: np.ndarray | None = None
    directions: np.ndarray | None = None
    point_ids: tuple | None = None
    extra: dict = field(default_factory=dict)
    source: str = ""

    def __post_init__(self):
        f = np.asarray(self.freq_hz, dtype=float)
        n = f.size
        if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ValueError(f"freq_hz must be positive and finite, shape (n,), got {f}")
        object.__setattr__(self, "freq_hz", f)
        object.__setattr__(self, "labels", tuple(str(s) for s in self.labels))
        if len(self.labels) != n:
            raise ValueError(f"{len(self.labels)} labels for {n} frequencies")
        self._check_per_mode(n)
        if self.shapes is not None:
            s = np.asarray(self.shapes)
            if s.ndim != 2 or s.shape[1] != n:
                raise ValueError(f"shapes must be (n_points, {n}), got {s.shape}")
            object.__setattr__(self, "shapes", s)
            if self.points is None:
                raise ValueError("shapes need points (n_points, 3)")
        if self.points is not None:
            self._check_points()

    def _check_per_mode(self, n: int) -> None:
        """``sigma_hz``, ``damping_ratio`` and ``components``: one entry per mode, sigmas positive."""
        for name in ("sigma_hz", "damping_ratio"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=float)
                if a.shape != (n,):
                    raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
                object.__setattr__(self, name, a)
        if self.sigma_hz is not None and not np.all(self.sigma_hz > 0):
            raise ValueError(f"sigma_hz must be > 0, got {self.sigma_hz}")
        if self.components is not None:
            object.__setattr__(self, "components", tuple(str(c) for c in self.components))
            if len(self.components) != n:
                raise ValueError(f"{len(self.components)} components for {n} frequencies")

    def _check_points(self) -> None:
        """``points`` (n_points, 3), ``directions`` (default +z), one shape row and one id per point."""
        p = np.asarray(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must be (n_points, 3), got {p.shape}")
        object.__setattr__(self, "points", p)
        if self.directions is None:
            d = np.tile([0.0, 0.0, 1.0], (p.shape[0], 1))
        else:
            d = np.asarray(self.directions, float)
        if d.shape != p.shape:
            raise ValueError(f"directions must be {p.shape}, got {d.shape}")
        object.__setattr__(self, "directions", d)
        if self.shapes is not None and self.shapes.shape[0] != p.shape[0]:
            raise ValueError(f"shapes have {self.shapes.shape[0]} rows for {p.shape[0]} points")
        ids = tuple(range(1, p.shape[0] + 1)) if self.point_ids is None else tuple(int(i) for i in self.point_ids)
        if len(ids) != p.shape[0]:
            raise ValueError(f"{len(ids)} point_ids for {p.shape[0]} points")
        object.__setattr__(self, "point_ids", ids)

    @property
    def n_modes(self) -> int:
        return self.freq_hz.size

    def with_sigma(self, *, rel: float | None = None, abs_hz: float | None = None) -> "MeasuredModes":
        """A copy whose missing (or all) sigmas are ``sqrt((rel f)^2 + abs_hz^2)``."""
        r = 0.0 if rel is None else rel
        a = 0.0 if abs_hz is None else abs_hz
        if r <= 0 and a <= 0:
            raise ValueError(f"need rel > 0 or abs_hz > 0, got rel={rel}, abs_hz={abs_hz}")
        return replace(self, sigma_hz=np.sqrt((r * self.freq_hz) ** 2 + a**2))

    def subset(self, index) -> "MeasuredModes":
        """The modes ``index`` (in that order)."""
        idx = np.asarray(index, dtype=int)
        pick = lambda t: None if t is None else tuple(t[i] for i in idx)  # noqa: E731
        return replace(
            self, labels=pick(self.labels), freq_hz=self.freq_hz[idx],
            sigma_hz=None if self.sigma_hz is None else self.sigma_hz[idx],
            damping_ratio=None if self.damping_ratio is None else self.damping_ratio[idx],
            components=pick(self.components),
            shapes=None if self.shapes is None else self.shapes[:, idx],
            extra={k: pick(v) for k, v in self.extra.items()},
        )


_KNOWN = {"label", "frequency_hz", "sigma_hz", "damping_ratio", "damping_pct", "component"}


def read_measured_csv(path: str | os.PathLike) -> MeasuredModes:
    """Read measured modes from a CSV (columns in the module docstring); ``#`` lines are comments.

    Raises
    ------
    uqbrake.inputs.csvfile.CSVInputError
        No such file, no rows, a missing ``label`` or ``frequency_hz`` column, a row with more
        fields than the header, or a value that is not a number (``frequency_hz`` and ``sigma_hz``:
        not a positive finite number); the message names the file, the line (counted from 1 with
        the header and comment lines) and the column.
    """
    path = Path(path)
    table = read_csv_table(path, what="measured modes (CSV with columns label, frequency_hz)",
                           hint='; labels holding commas must be quoted, e.g. "(2,0)"')
    table.require("label", "frequency_hz")
    rows, cols = table.rows, set(table.columns)

    def num(col, positive=False):
        if col not in cols or all(r[col].strip() == "" for r in rows):
            return None
        return np.array(table.numbers(col, positive=positive, empty=math.nan))

    damping = num("damping_ratio")
    if damping is None and (pct := num("damping_pct")) is not None:
        damping = pct / 100.0
    sigma = num("sigma_hz", positive=True)
    if sigma is not None and np.isnan(sigma).any():
        k = int(np.flatnonzero(np.isnan(sigma))[0])
        raise CSVInputError(f"{path}: line {table.lines[k]}, column 'sigma_hz': '' is not a positive finite "
                            "number; give every mode's sigma_hz or none")
    comp = tuple(r["component"] for r in rows) if "component" in cols else None
    extra = {c: tuple(r[c] for r in rows) for c in table.columns if c not in _KNOWN}
    return MeasuredModes(
        labels=tuple(r["label"].strip() for r in rows), freq_hz=np.array(table.numbers("frequency_hz", positive=True)),
        sigma_hz=sigma, damping_ratio=damping, components=comp, extra=extra, source=str(path),
    )


def write_measured_csv(measured: MeasuredModes, path: str | os.PathLike) -> Path:
    """Write the frequency table of ``measured`` (shapes are not written: use UFF)."""
    path = Path(path)
    cols = ["label", "frequency_hz"]
    if measured.sigma_hz is not None:
        cols.append("sigma_hz")
    if measured.damping_ratio is not None:
        cols.append("damping_ratio")
    if measured.components is not None:
        cols.append("component")
    cols += list(measured.extra)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for i in range(measured.n_modes):
            row = [measured.labels[i], repr(float(measured.freq_hz[i]))]
            if measured.sigma_hz is not None:
                row.append(repr(float(measured.sigma_hz[i])))
            if measured.damping_ratio is not None:
                row.append(repr(float(measured.damping_ratio[i])))
            if measured.components is not None:
                row.append(measured.components[i])
            row += [measured.extra[c][i] for c in measured.extra]
            w.writerow(row)
    return path


def _meta(s: str) -> dict:
    out = {}
    for part in str(s).split(";"):
        if "=" in part:
            k, v = part.split("=", 1)
            out[k.strip()] = v.strip()
    return out


def write_measured_uff(measured: MeasuredModes, path: str | os.PathLike) -> Path:
    """Write node coordinates (dataset 15) and one dataset 55 (normal mode) per mode."""
    import pyuff

    if measured.shapes is None:
        raise ValueError("write_measured_uff needs mode shapes (and points); use write_measured_csv")
    path = Path(path)
    if path.exists():
        path.unlink()
    uff = pyuff.UFF(str(path))
    ids = np.asarray(measured.point_ids, dtype=int)
    p = measured.points
    uff.write_sets(pyuff.prepare_15(node_nums=ids, def_cs=np.zeros_like(ids), disp_cs=np.zeros_like(ids),
                                    color=np.ones_like(ids), x=p[:, 0], y=p[:, 1], z=p[:, 2]), mode="add")
    shapes = np.real_if_close(measured.shapes)
    if np.iscomplexobj(shapes):
        raise ValueError("write_measured_uff writes real normal modes; got complex shapes")
    d = measured.directions
    for j in range(measured.n_modes):
        meta = f"label={measured.labels[j]}"
        if measured.components is not None:
            meta += f";component={measured.components[j]}"
        if measured.sigma_hz is not None:
            meta += f";sigma_hz={float(measured.sigma_hz[j])!r}"
        s = shapes[:, j]
        ds = pyuff.prepare_55(
            id1="uqbrake measured modes", id2=measured.source[:80] or "NONE", id3="NONE", id4=meta, id5="NONE",
            model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3,
            r1=s * d[:, 0], r2=s * d[:, 1], r3=s * d[:, 2], load_case=1, mode_n=j + 1,
            freq=float(measured.freq_hz[j]), modal_m=0.0,
            modal_damp_vis=0.0 if measured.damping_ratio is None else float(measured.damping_ratio[j]),
            modal_damp_his=0.0, node_nums=ids,
        )
        uff.write_sets(ds, mode="add")
    return path


def read_measured_uff(path: str | os.PathLike) -> MeasuredModes:
    """Read datasets 15 (coordinates) and 55 (normal modes) of a UFF file.

    Shapes are the responses projected on each node's unit direction, taken as the direction of the
    largest response over all modes (out of plane for a rotor); labels default to ``mode<k>``.
    """
    import pyuff

    path = Path(path)
    _check_exists(path)
    try:
        uff = pyuff.UFF(str(path))
        types = list(uff.get_set_types())
        sets = uff.read_sets()
    except Exception as exc:  # noqa: BLE001 - pyuff raises anything from a malformed file
        raise CSVInputError(f"{path}: not a readable UFF file ({type(exc).__name__}: {exc}); expected "
                            "universal file datasets 15 and 55") from None
    if not types:
        raise CSVInputError(f"{path}: not a readable UFF file (no datasets found); expected universal file "
                            "datasets 15 and 55")
    if not isinstance(sets, list):
        sets = [sets]
    coords = [s for s in sets if s["type"] in (15, 2411)]
    modes = [s for s in sets if s["type"] == 55 and int(s.get("analysis_type", 0)) == 2]
    if not modes:
        raise ValueError(f"{path}: no dataset 55 with analysis type 2 (normal modes); set types {types}")
    nodes = np.asarray(modes[0]["node_nums"], dtype=int)
    resp = np.stack([np.column_stack([np.asarray(m.get(f"r{k}", np.zeros(nodes.size)), float) for k in (1, 2, 3)])
                     for m in modes], axis=2)  # (n_nodes, 3, n_modes)
    for m in modes[1:]:
        if not np.array_equal(np.asarray(m["node_nums"], dtype=int), nodes):
            raise ValueError(f"{path}: datasets 55 list different nodes; expected the same set in each")
    points = None
    if coords:
        c = coords[0]
        cid = np.asarray(c["node_nums"], dtype=int)
        where = {int(i): k for k, i in enumerate(cid)}
        missing = [int(i) for i in nodes if int(i) not in where]
        if missing:
            raise ValueError(f"{path}: nodes {missing[:10]} have responses but no coordinates")
        xyz = np.column_stack([np.asarray(c[k], float) for k in ("x", "y", "z")])
        points = xyz[[where[int(i)] for i in nodes]]
    norm = np.sqrt((resp**2).sum(axis=2))  # (n_nodes, 3)
    dirs = np.zeros((nodes.size, 3))
    dirs[np.arange(nodes.size), np.argmax(norm, axis=1)] = 1.0
    shapes = np.einsum("nkm,nk->nm", resp, dirs)
    metas = [_meta(m.get("id4", "")) for m in modes]
    labels = tuple(md.get("label", f"mode{k + 1}") for k, md in enumerate(metas))
    comps = tuple(md["component"] for md in metas) if all("component" in md for md in metas) else None
    sig = np.array([float(md["sigma_hz"]) for md in metas]) if all("sigma_hz" in md for md in metas) else None
    return MeasuredModes(
        labels=labels, freq_hz=np.array([float(m["freq"]) for m in modes]), sigma_hz=sig,
        damping_ratio=np.array([float(m.get("modal_damp_vis", 0.0)) for m in modes]), components=comps,
        shapes=shapes if points is not None else None, points=points,
        directions=dirs if points is not None else None,
        point_ids=tuple(int(i) for i in nodes) if points is not None else None, source=str(path),
    )


def _check_exists(path: Path) -> None:
    """Refuse a measured-data path that is not an existing file."""
    if path.is_dir():
        raise CSVInputError(f"{path}: is a folder; expected a measured-modes file (.csv, .uff or .unv)")
    if not path.is_file():
        raise CSVInputError(f"{path}: no such file; expected a measured-modes file (.csv, .uff or .unv)")


def read_measured(path: str | os.PathLike) -> MeasuredModes:
    """:func:`read_measured_csv` or :func:`read_measured_uff` by suffix (``.csv``; ``.uff``/``.unv``).

    Raises
    ------
    uqbrake.inputs.csvfile.CSVInputError
        An unknown suffix, no such file, or an unreadable file (the message starts with its name).
    ValueError
        Contents that do not make measured modes (see :class:`MeasuredModes`).
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return read_measured_csv(path)
    if suffix in (".uff", ".unv"):
        return read_measured_uff(path)
    raise CSVInputError(f"{path}: unknown measured-data suffix {suffix!r}; expected .csv, .uff or .unv")


@dataclass(frozen=True)
class PointMap:
    """Measured points matched to model observation points.

    ``model_index[k]`` is the model observation point of measured point ``measured_index[k]``;
    ``unmatched`` are measured points with no model point within the tolerance.
    """

    measured_index: np.ndarray
    model_index: np.ndarray
    distance: np.ndarray
    unmatched: tuple


def map_points(measured_points, model_points, *, tol: float) -> PointMap:
    """Match each measured point to the nearest model point within ``tol`` [m] (one-to-one).

    Parameters
    ----------
    measured_points : array_like, shape (n_meas, 3) [m]
    model_points : array_like, shape (n_model, 3) [m]
    tol : float [m]

    Returns
    -------
    PointMap
    """
    from scipy.optimize import linear_sum_assignment
    from scipy.spatial.distance import cdist

    a = np.asarray(measured_points, float)
    b = np.asarray(model_points, float)
    d = cdist(a, b)
    big = 1e6 * (d.max() + tol + 1.0)
    rows, cols = linear_sum_assignment(np.where(d <= tol, d, big))
    ok = d[rows, cols] <= tol
    unmatched = tuple(sorted(set(range(a.shape[0])) - set(rows[ok].tolist())))
    return PointMap(rows[ok], cols[ok], d[rows[ok], cols[ok]], unmatched)

