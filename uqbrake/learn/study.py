"""``uqbrake learn``: active learning of P[any mode unstable] for a study, into its run store.

The study's design of ``n`` rows is the Monte Carlo population; the learner runs only the rows it
chooses (:func:`uqbrake.run.runner.run_study` with ``only=``), so the store is an ordinary,
resumable store whose other rows stay pending, and a later ``uqbrake run`` on it completes the
direct Monte Carlo. The surrogate works on the design's parameter columns standardised by the
population's mean and spread. Every round is appended to ``learn.jsonl`` in the store (what was
chosen, why, the learning function there, the family that governed it and the estimate before
it); the outcome goes to ``learn.json``. The event is "any mode unstable", or "a mode in a
frequency band unstable"; the runs' signs are that event's exact flag, and the surrogate learns a
margin of it: one per realisation (:mod:`uqbrake.learn.margins`), or one per tracked mode family in
a series system (``margin="families"``, :mod:`uqbrake.learn.families`).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from uqbrake.learn.criteria import LearnedProbability, StopRule
from uqbrake.learn.families import MAX_FAMILIES, REFERENCES, family_components, reference_candidates
from uqbrake.learn.loop import LearnRound, active_learning
from uqbrake.learn.margins import MARGINS, realisation_margins

__all__ = ["LearnSummary", "learn_study", "LEDGER", "LEARN_MARGINS", "store_family_margins"]

#: limit states ``uqbrake learn`` takes: those of :data:`uqbrake.learn.margins.MARGINS`, one per
#: realisation, or ``"families"``: one per tracked mode family, in a series system
#: (:mod:`uqbrake.learn.families`)
LEARN_MARGINS = (*MARGINS, "families")

#: the rounds' ledger inside the store
LEDGER = "learn.jsonl"


@dataclass(frozen=True)
class LearnSummary:
    """What ``uqbrake learn`` reports.

    Attributes
    ----------
    store : str
    n_population : int
    n_runs : int
        Oracle runs the learner used (resumed ones included).
    p : float
        P[unstable] learned on the population.
    interval : tuple of float
        Surrogate and sampling error combined (``LearnedProbability.low, high``).
    surrogate_interval : tuple of float
    sampling_interval : tuple of float
    stop : str
    margin : str
    surrogate : str
    band : list of float or None
        [Hz]
    rounds : int
    history : tuple of dict
        ``{"n_runs", "p", "low", "high"}`` after each round.
    p_runs : float
        Share of the runs themselves that is unstable (biased by the choice: a check, not an estimate).
    audit : dict or None
        With ``audit > 0``: :class:`uqbrake.learn.audit.AuditedProbability` as a dict, the learned P
        checked on random runs held out of the fit, and ``"runs"``, their design indices.
    """

    store: str
    n_population: int
    n_runs: int
    p: float
    interval: tuple
    surrogate_interval: tuple
    sampling_interval: tuple
    stop: str
    margin: str
    surrogate: str
    band: list | None
    rounds: int
    history: tuple
    p_runs: float
    audit: dict | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def _estimate_dict(e: LearnedProbability | None):
    return None if e is None else {k: (int(v) if k == "n_population" else float(v)) for k, v in asdict(e).items()}


def _append(path: Path, entry: dict) -> None:
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry, allow_nan=False, default=float) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def store_family_margins(root, *, band: tuple | None = None, max_families: int = MAX_FAMILIES,
                         references: int = REFERENCES) -> tuple:
    """Family limit states of a store's finished realisations, tracked together.

    Parameters
    ----------
    root : path
        The run store (its records keep mode shapes).
    band : (float, float), optional
        [Hz] (:func:`uqbrake.learn.families.family_margins`).
    max_families : int
        :func:`uqbrake.learn.families.closest_families`.
    references : int
        Reference realisations tried (:func:`uqbrake.learn.families.best_tracking`).

    Returns
    -------
    margins : pandas.DataFrame
        Rows: design indices; columns: the families kept, most critical first; where a family is
        absent, its most stable margin (:func:`uqbrake.learn.families.fill_absent`).
    labels : list of str
        ``"family F (f Hz)"`` per column, ``f`` its median frequency.
    """
    from uqbrake.analysis.occurrence import read_study, track_studies

    study = read_study(root)
    fm, tracking = family_components(lambda ref: track_studies([study], reference=ref),
                                     reference_candidates(study.ids, references), band=band,
                                     max_families=max_families)
    fm.index = [int(str(r).rsplit(":", 1)[1]) for r in fm.index]
    med = tracking.families.set_index("family")["freq_hz_median"]
    return fm, [f"family {int(c)} ({float(med[c]):.0f} Hz)" for c in fm.columns]


def learn_study(spec, out, *, budget: int, n_initial: int | None = None, batch: int | None = None,
                target: float = 0.005, margin: str = "invariant", surrogate: str = "gp", band: tuple | None = None,
                workers: int | None = None, seed: int | None = None, progress: bool | None = False,
                max_families: int = MAX_FAMILIES, references: int = REFERENCES, audit: int = 0) -> LearnSummary:
    """Learn the study's P[any mode unstable] with at most ``budget`` oracle runs.

    Parameters
    ----------
    spec : StudySpec
        Its ``n`` is the population size (an MC or LHS design is best; larger is cheaper than it
        looks: only chosen rows run).
    out : path
        The run store (created, or resumed: its finished rows count as runs already made).
    budget : int
        Oracle runs at most, the initial design included.
    n_initial : int, optional
        Space-filling start; default ``max(2 d + 2, 8)`` with ``d`` uncertain parameters.
    batch : int, optional
        Rows per round (default the number of workers).
    target : float
        Surrogate half-width in P to stop at (absolute).
    margin : {"invariant", "pairs", "growth", "families"}
        :data:`LEARN_MARGINS`; ``"families"`` tracks the runs' modes every round and fits one
        surrogate per family (at most ``max_families``), the event being their series system.
    surrogate : {"gp", "classifier"}
        GP regression of the margin, GP classifier of its sign (:data:`uqbrake.learn.loop.SURROGATES`),
        or ``"pce"``: a sparse PCE of the margin on the inputs' own polynomials with bootstrap spread
        (:func:`uqbrake.learn.loop.pce_limit_state`).
    band : (float, float), optional
        The event is an unstable mode in this band [Hz] (default: any mode).
    workers : int, optional
        Local processes per round (default the spec's).
    seed : int, optional
        Of the start and the surrogate's restarts (default the study's seed).
    progress : bool, optional
    max_families : int
        With ``margin="families"``: families fitted at most (those ever unstable, then the closest).
    references : int
        With ``margin="families"``: reference realisations tried when tracking the runs (the one
        giving the fewest families is kept).
    audit : int
        Runs of the budget kept for a final check on random rows held out of the fit
        (:mod:`uqbrake.learn.audit`): the learned P corrected by them, with an interval that does not
        rest on the surrogate's own error model. On a resumed store an earlier audit's rows count as
        learning runs and a new audit is drawn.

    Returns
    -------
    LearnSummary
    """
    from uqbrake.run.runner import design_table, run_study

    from uqbrake.learn.loop import SURROGATES

    if margin not in LEARN_MARGINS:
        raise ValueError(f"margin must be one of {LEARN_MARGINS}, got {margin!r}")
    if budget < 2:
        raise ValueError(f"budget must be at least 2 oracle runs, got {budget}")
    if not 0 <= audit <= budget - 2:
        raise ValueError(f"audit must be between 0 and the budget less 2 ({budget - 2}) runs, got {audit}")
    if surrogate not in (*SURROGATES, "pce"):
        raise ValueError(f"surrogate must be one of {(*SURROGATES, 'pce')}, got {surrogate!r}")
    names = list(spec.parameters)
    d = len(names)
    workers = int(workers or spec.run.workers)
    batch = int(batch or workers)
    n_initial = int(n_initial or max(2 * d + 2, 8))
    rng = np.random.default_rng(spec.seed if seed is None else seed)
    design = design_table(spec)
    X = design[names].to_numpy(float)
    sd = X.std(axis=0)
    mu_x, sd_x = X.mean(axis=0), np.where(sd > 0, sd, 1.0)
    points = (X - mu_x) / sd_x
    fit = surrogate
    if surrogate == "pce":
        from uqbrake.learn.loop import pce_limit_state

        fit = pce_limit_state([spec.parameters[nm] for nm in names], lambda P: mu_x + sd_x * np.asarray(P))
    root = Path(out)
    ledger = root / LEDGER

    tables = {(int(spec.n), (int(spec.n),)): design}   # run_study's design tables, by sizes: made once

    def evaluate(indices):
        idx = np.asarray(indices, dtype=np.int64)
        run_study(spec, root, workers=workers, only=idx.tolist(), progress=progress, design_tables=tables)
        res = pd.read_parquet(root / "results.parquet")
        sub = res[res["index"].isin(idx)]
        g = realisation_margins(sub, "pairs" if margin == "families" else margin, band=band)
        # the event's exact flag: a mode (in the band) past the CEA's threshold
        flag = realisation_margins(sub, "growth", band=band) > 0
        return (np.array([g.get(int(i), np.nan) for i in idx], float),
                np.array([bool(flag.get(int(i), False)) for i in idx]))

    def components(known):
        fm, labels = store_family_margins(root, band=band, max_families=max_families, references=references)
        return fm.reindex(np.asarray(known, dtype=np.int64)).to_numpy(float), labels

    initial = None
    if (root / "results.parquet").is_file():
        done = np.unique(pd.read_parquet(root / "results.parquet", columns=["index"])["index"].to_numpy())
        if done.size >= 2:
            initial = done.astype(np.int64)

    def record(r: LearnRound):
        root.mkdir(parents=True, exist_ok=True)
        _append(ledger, {"round": r.round, "n_runs": r.n_runs, "reason": r.reason if initial is None or r.round
                         else "resumed", "chosen": list(r.chosen),
                         "u": [None if not np.isfinite(x) else x for x in r.u],
                         "governing": list(r.governing), "estimate_before": _estimate_dict(r.estimate)})

    res = active_learning(evaluate, points, n_initial=n_initial, rule=StopRule(budget=budget, target=target),
                          rng=rng, batch=batch, fit=fit, on_round=record, initial=initial,
                          components=components if margin == "families" else None, audit=audit)
    e = res.estimate
    ok = np.isfinite(res.g)
    summary = LearnSummary(
        store=str(root), n_population=int(spec.n), n_runs=res.n_runs, p=e.p, interval=(e.low, e.high),
        surrogate_interval=(e.surrogate_low, e.surrogate_high), sampling_interval=(e.sampling_low, e.sampling_high),
        stop=res.stop, margin=margin, surrogate=surrogate, band=None if band is None else [float(b) for b in band],
        rounds=len(res.rounds),
        history=tuple({"n_runs": n, "p": h.p, "low": h.low, "high": h.high} for n, h in res.history),
        p_runs=float(np.mean(res.unstable[ok])) if ok.any() else float("nan"),
        audit=None if res.audit is None else {**res.audit.to_dict(), "runs": [int(i) for i in res.audit_runs]})
    _append(ledger, {"stop": res.stop, "n_runs": res.n_runs, "estimate": _estimate_dict(e),
                     **({} if res.audit is None else {"audit": res.audit.to_dict()})})
    (root / "learn.json").write_text(json.dumps(summary.to_dict(), indent=2, default=float) + "\n")
    return summary
