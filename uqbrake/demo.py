"""``uqbrake demo``: the built-in default study end to end — sample, run, track, MC statistics,
surrogate + Sobol, report.

What the demo runs, and why:

* the default (``--fe`` names it explicitly): the paper's FE brake on its coarse mesh under both
  friction laws with small samples, sized to finish within minutes on a 2-core machine. It runs
  ``uqbrake/data/studies/demo_fe_coulomb.toml`` and ``demo_fe_velocity.toml`` (n = 24 per law on
  the nominal corrected basis of ``oracle/fe/ritz.py``), the deterministic smooth and rough
  baselines and the paper's dyno squeal lines, and summarises the coarse brake's calibration
  against the paper's Table 1. Its measured cost is in ``docs/results/speed.md``.
* ``--tub``: the same pipeline on the TU Berlin brake matrices
  (``uqbrake/data/studies/demo_tub.toml``: 4669 DOF, full-space CEA, uncertain disc speed and
  friction-stiffness scale, 60 LHS realisations, deterministic smooth baseline; no measured
  squeal data). The matrices (``data/tub-brake-4669dof``, 9 MB) are part of a source checkout,
  not of the installed package: outside a checkout ``--tub`` stops with a one-line error.
* ``--full``: the paper-scale study, ``uqbrake/data/studies/paper_coulomb.toml`` and
  ``paper_velocity.toml`` (FE brake, default mesh, 140 + 180 LHS realisations) with the
  deterministic smooth and rough baselines and the paper's dyno squeal frequencies — hours on a
  workstation, meant for a Dask cluster (``--scheduler``).
* ``--spec``: any other specs (one per friction law) through the same steps.

Every step resumes: the run stores keep finished records.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from uqbrake.errors import UqbrakeError
from uqbrake.resources import data_path

__all__ = ["CALIBRATION_REPORT", "DEFAULT_SPEC", "FE_SPECS", "FULL_SPECS", "DemoPlan", "DemoResult", "demo_plan",
           "fe_tracker_settings", "run_demo", "tub_matrices"]

#: The TU Berlin matrices study of ``--tub`` (package data; the matrices themselves are in the
#: source checkout's ``data/tub-brake-4669dof``, see :func:`tub_matrices`).
DEFAULT_SPEC = data_path("studies/demo_tub.toml")
#: The coarse-mesh FE studies of ``--fe`` (package data; n = 24 per law, nominal basis).
FE_SPECS = tuple(data_path(f"studies/demo_fe_{law}.toml") for law in ("coulomb", "velocity"))
#: The calibration of the coarse FE brake against the paper's Table 1 (shown by ``--fe`` and ``--full``).
CALIBRATION_REPORT = data_path("calibration/table1_coarse.json")
#: The paper-scale studies of ``--full`` (package data).
FULL_SPECS = tuple(data_path(f"studies/paper_{law}.toml") for law in ("coulomb", "velocity"))


@dataclass(frozen=True)
class DemoPlan:
    """What a demo runs.

    Attributes
    ----------
    specs : tuple of Path
        One study spec per friction law.
    laws : tuple of str or None
        Names of the studies in comparisons (``None``: the study names).
    n : int or None
        Sample size per study instead of each spec's ``study.n``.
    baselines : bool
        Run the deterministic smooth/rough baselines.
    measured : str or None
        ``--measured`` of the report (``"paper"``, a CSV path, or ``None``).
    description : str
        One paragraph printed first and shown in the report.
    calibration : Path or None
        A ``uqbrake calibrate`` JSON report summarised in the report's model section.
    """

    specs: tuple
    laws: tuple | None = None
    n: int | None = None
    baselines: bool = True
    measured: str | None = None
    description: str = ""
    calibration: Path | None = None

    def __post_init__(self):
        if not self.specs:
            raise UqbrakeError("a demo needs at least one study spec, got none")
        if self.laws is not None and len(self.laws) != len(self.specs):
            raise UqbrakeError(f"expected one law name per spec ({len(self.specs)}), got {len(self.laws)}: "
                               f"{list(self.laws)}")
        if self.n is not None and int(self.n) < 1:
            raise UqbrakeError(f"n: expected an integer >= 1, got {self.n}")
        missing = [str(p) for p in self.specs if not Path(p).is_file()]
        if missing:
            raise FileNotFoundError(f"demo spec(s) not found: {missing}")


def demo_plan(*, full: bool = False, fe: bool = False, tub: bool = False, specs: Sequence | None = None,
              laws: Sequence[str] | None = None, n: int | None = None, baselines: bool | None = None,
              measured: str | None = None) -> DemoPlan:
    """The default demo (the coarse FE study; ``fe`` says so explicitly), the TU Berlin matrices
    (``tub``), the paper-scale study (``full``), or given ``specs``."""
    if sum(map(bool, (full, fe, tub, specs))) > 1:
        raise UqbrakeError("choose one of full, fe, tub and specs, got "
                           f"{[k for k, v in dict(full=full, fe=fe, tub=tub, specs=specs).items() if v]}")
    if specs:
        desc = (f"Custom demo: {', '.join(Path(s).name for s in specs)}"
                + (f", n = {n} per study" if n else "") + ".")
        return DemoPlan(tuple(Path(s) for s in specs), tuple(laws) if laws else None, n,
                        True if baselines is None else baselines, measured, desc)
    if full:
        desc = ("Paper-scale study: the FE brake (default mesh) under the Coulomb and the velocity-dependent "
                "law, 140 + 180 optimised-LHS realisations" + (f" (n = {n} each instead)" if n else "")
                + ", deterministic smooth and rough baselines, compared with the paper's dyno squeal frequencies.")
        return DemoPlan(FULL_SPECS, tuple(laws) if laws else ("coulomb", "velocity"), n,
                        True if baselines is None else baselines, "paper" if measured is None else measured, desc,
                        CALIBRATION_REPORT)
    from uqbrake.study.spec import load_spec

    if not tub:
        n_fe = n or load_spec(FE_SPECS[0]).n
        desc = ("Default demo: the paper's FE brake on the coarse mesh under the Coulomb and the "
                f"velocity-dependent law, n = {n_fe} optimised-LHS realisations each, deterministic smooth and rough "
                "baselines, compared with the paper's dyno squeal frequencies. Small samples: intervals are wide.")
        return DemoPlan(FE_SPECS, tuple(laws) if laws else ("coulomb", "velocity"), n,
                        True if baselines is None else baselines, "paper" if measured is None else measured, desc,
                        CALIBRATION_REPORT)
    tub_matrices()
    n_default = load_spec(DEFAULT_SPEC).n
    desc = ("TU Berlin brake demo: NOT the paper's FE brake but the same pipeline on the TU Berlin brake "
            f"matrices (full-space CEA), n = {n or n_default} LHS realisations of uncertain disc speed W and "
            "friction-stiffness scale f, with the deterministic smooth baseline; no measured squeal data for this "
            "brake. 'uqbrake demo' runs the paper's FE brake on the coarse mesh, 'uqbrake demo --full' the "
            "paper-scale FE study.")
    return DemoPlan((DEFAULT_SPEC,), tuple(laws) if laws else None, n, True if baselines is None else baselines,
                    measured, desc)


def tub_matrices() -> Path:
    """The folder of TU Berlin brake matrices that ``--tub`` reads (``oracle.dir`` of :data:`DEFAULT_SPEC`,
    relative to that file): ``data/tub-brake-4669dof`` of a source checkout.

    Returns
    -------
    Path
        An existing folder.

    Raises
    ------
    UqbrakeError
        The folder is missing: the matrices (9 MB) are not shipped with the package, so an
        installed uqbrake outside a source checkout has none.
    """
    import tomllib

    folder = (DEFAULT_SPEC.parent / tomllib.loads(DEFAULT_SPEC.read_text())["oracle"]["dir"]).resolve()
    if not folder.is_dir():
        raise UqbrakeError(f"the --tub demo needs the TU Berlin brake matrices of a source checkout "
                           f"(data/tub-brake-4669dof, 9 MB, not shipped with the package); expected the folder "
                           f"{folder}, which does not exist: run it from a clone of the repository installed with "
                           f"'pip install -e .'")
    return folder


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` did.

    Attributes
    ----------
    plan : DemoPlan
    stores : tuple of Path
    runs : tuple of :class:`uqbrake.run.runner.RunSummary`
    report : :class:`uqbrake.report.ReportFiles`
    n_families : int
    timings : dict stage -> wall seconds
    """

    plan: DemoPlan
    stores: tuple
    runs: tuple
    report: object
    n_families: int
    timings: dict = field(default_factory=dict)

    @property
    def wall_s(self) -> float:
        return float(sum(self.timings.values()))


def fe_tracker_settings(store):
    """Tracker settings for FE brake stores: MAC on the rotor's observation rows (the pads' observed
    shapes change with every realisation's contact state), a 5 % cluster window and a 5 % bound on
    coupled families (measured on 200 coarse realisations: 129 families instead of 688;
    ``experiments/results/paper_fig5_coarse100/README.md``)."""
    from uqbrake.analysis.occurrence import store_mac_rows
    from uqbrake.modes.tracking import TrackerSettings

    return TrackerSettings(cluster_rtol=0.05, coupled_span_rtol=0.05, mac_rows=store_mac_rows(store, "auto"))


def _make_output_folder(out: Path) -> None:
    """Create ``out`` if missing, with a ``.gitignore`` of ``*`` in it, so that git leaves the
    demo's output alone wherever it is written (in a clone, the folder shows in no ``git status``).
    An existing folder is used as it is."""
    if out.exists():
        return
    out.mkdir(parents=True)
    (out / ".gitignore").write_text("# written by `uqbrake demo`: its output is not for version control\n*\n")


def run_demo(out, plan: DemoPlan | None = None, *, workers: int | None = None, scheduler=None,
             progress: bool | None = None, seed: int = 0, echo: Callable[[str], None] = print,
             report_options: dict | None = None) -> DemoResult:
    """Run a demo plan into ``out``: ``out/stores/<study>`` (resumable) and ``out/report``.

    A new ``out`` gets a ``.gitignore`` that ignores everything in it.

    Parameters
    ----------
    out : path
    plan : DemoPlan, optional
        Default :func:`demo_plan` ().
    workers, scheduler
        As for :func:`uqbrake.run.runner.run_study`.
    progress : bool or None
        Progress bar of the oracle runs (``None``: when stderr is a terminal).
    seed : int
        Seed of the PCE bootstrap and the surrogate MC.
    echo : callable
        Where the step lines go.
    report_options : dict, optional
        Extra keyword arguments of :func:`uqbrake.report.build_report`.

    Returns
    -------
    DemoResult

    Notes
    -----
    The realisations and the report are computed with one BLAS/OpenMP thread, as ``uqbrake demo``
    computes them, and the caller's thread settings are restored on return.
    """
    from uqbrake.stats.mc import load_measured_squeal
    from uqbrake.report import build_report
    from uqbrake.report.render import format_hz
    from uqbrake.run.runner import run_study
    from uqbrake.run.threads import blas_threads
    from uqbrake.study.spec import load_spec

    plan = plan or demo_plan()
    out = Path(out)
    _make_output_folder(out)
    echo(plan.description)
    timings: dict = {}
    specs = [load_spec(p) for p in plan.specs]
    names = [sp.name for sp in specs]
    if len(set(names)) != len(names):
        raise UqbrakeError(f"the demo's specs need distinct study names, got {names}")
    stores, runs = [], []
    for sp in specs:
        store = out / "stores" / sp.name
        echo(f"[run] {sp.name}: {plan.n or sp.n} realisations of {sp.oracle.name} -> {store}")
        t0 = time.perf_counter()
        summary = run_study(sp, store, workers=workers, scheduler=scheduler, n=plan.n, progress=progress)
        timings[f"run {sp.name}"] = time.perf_counter() - t0
        echo(f"      {summary.n_done}/{summary.n_design} done, {summary.n_failed} failed, {summary.n_computed} "
             f"computed now in {summary.wall_s:.1f} s")
        if summary.n_done == 0:
            raise RuntimeError(f"{sp.name}: no realisation finished ({summary.n_failed} failed); see {store}")
        stores.append(store)
        runs.append(summary)
    measured = None
    if plan.measured is not None:
        measured = load_measured_squeal(None if plan.measured == "paper" else plan.measured)
    echo("[report] tracking, MC statistics, PCE surrogates and Sobol indices, figures")
    t0 = time.perf_counter()
    report_options = dict(report_options or {})
    analysis_options = report_options.get("analysis_options", {})
    if all(sp.oracle.name == "fe_brake" for sp in specs) and "settings" not in analysis_options:
        report_options["analysis_options"] = {**analysis_options, "settings": fe_tracker_settings(stores[0])}
    with blas_threads(1):  # as ``uqbrake demo`` computes it, whatever the caller's thread settings
        files = build_report(stores, out / "report", laws=plan.laws, baselines=plan.baselines, measured_hz=measured,
                             notes=[plan.description], surrogate_options={"seed": seed},
                             calibration=plan.calibration, **report_options)
    timings["report"] = time.perf_counter() - t0
    import json

    content = json.loads(files.json.read_text())
    fam = content["families"]
    echo(f"      {fam['n_families']} families, {fam['n_unstable']} unstable in some realisation, "
         f"{fam['n_robust']} robust; {len(content['surrogates'])} surrogates")
    for r in content["table"]:
        ps = ", ".join(f"{lw} {100 * r['p'][lw]:.0f} % ({r['k'][lw]}/{r['n'][lw]})" for lw in fam["laws"])
        echo(f"      family {r['family']} at {format_hz(r['freq_hz'])} Hz: {ps}{' (robust)' if r['robust'] else ''}")
    echo(f"[done] {sum(timings.values()):.1f} s -> {files.html}")
    return DemoResult(plan, tuple(stores), tuple(runs), files, int(fam["n_families"]), timings)
