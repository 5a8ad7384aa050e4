"""Which declared parameters to calibrate: forward selection judged by held-out modes.

A model can declare more uncertain parameters than a modal test determines (ten geometry and
material parameters against nine paired frequencies). Fitting all of them fits the noise and the
model's own errors; the question is which of them the data can carry. The judge is the
leave-modes-out score (:func:`uqbrake.calibration.diagnosis.cross_validate`: every fold of modes
predicted by a fit without it). Two searches:

- ``"forward"``: starting from the parameters always fitted, each step adds the declared parameter
  that lowers the score most, and stops when no addition lowers it by at least the fraction
  ``min_gain``;
- ``"exhaustive"``: every subset of each size up to ``max_params`` is fitted and scored (a greedy
  step misses parameters that help only together, or a first choice that lands on a bound); the
  best set of each size is a step of the path, and the set chosen is the smallest one that no
  larger best set beats by ``min_gain`` (every size is tried: sets that help only together show).

Either way a fold's training modes must outnumber the fitted parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from uqbrake.calibration.diagnosis import cross_validate, leave_out_folds
from uqbrake.calibration.fit import CalibrationProblem, FitResult, fit

__all__ = ["SelectionStep", "DeclaredSelection", "select_declared", "score_set"]


@dataclass(frozen=True)
class SelectionStep:
    """One fitted set of declared parameters.

    Attributes
    ----------
    names : tuple of str
    fit : FitResult
        Fitted on every paired mode.
    heldout_score : float
        Mean squared held-out error in units of each mode's sigma.
    heldout_error_pct : ndarray, shape (n_pairs,)
        Each mode's held-out prediction error [%].
    """

    names: tuple
    fit: FitResult
    heldout_score: float
    heldout_error_pct: np.ndarray

    @property
    def heldout_mean_abs_pct(self) -> float:
        """Mean |held-out error| [%]."""
        return float(np.mean(np.abs(self.heldout_error_pct)))


@dataclass(frozen=True)
class DeclaredSelection:
    """Outcome of :func:`select_declared`: the chosen step and every step tried.

    Attributes
    ----------
    chosen : SelectionStep
    path : tuple of SelectionStep
        The accepted steps in order (``path[-1] is chosen``).
    tried : tuple of tuple of SelectionStep
        For each step, every addition tried (best first).
    stop_reason : str
    """

    chosen: SelectionStep
    path: tuple
    tried: tuple
    stop_reason: str


def score_set(problem, names, folds, start=None, method: str = "trf") -> SelectionStep:
    """Fit ``names`` on every paired mode and score them by the folds ``folds`` (a :class:`SelectionStep`)."""
    res = fit(problem, names, theta0=start, method=method)
    cv = cross_validate(problem, names, res.theta, folds, method=method)
    f = problem.measured.freq_hz[problem.reference_pairing.measured]
    return SelectionStep(tuple(names), res, cv.score, 100.0 * cv.error_hz / f)


def select_declared(problem: CalibrationProblem, names: Sequence[str], *, always: Sequence[str] = (),
                    holdout: int = 3, seed: int = 0, method: str = "trf", min_gain: float = 0.05,
                    max_params: int | None = None, search: str = "forward", progress=None) -> DeclaredSelection:
    """Forward selection of declared parameters by the leave-modes-out score (module docstring).

    Parameters
    ----------
    problem : CalibrationProblem
    names : sequence of str
        Parameters the selection may add.
    always : sequence of str
        Parameters fitted at every step (may be empty).
    holdout : int
        Modes held out per fold.
    seed : int
        Seeds the fold assignment (the same folds for every step).
    method : {"trf", "gauss-newton"}
    min_gain : float
        Smallest relative decrease of the held-out score that admits a parameter.
    max_params : int, optional
        Largest set (default: one fewer than the training modes of the largest fold).
    search : {"forward", "exhaustive"}
        Module docstring.
    progress : callable, optional
        ``progress(iterable) -> iterable`` over the sets of the exhaustive search.

    Returns
    -------
    DeclaredSelection
    """
    if not 0.0 <= min_gain < 1.0:
        raise ValueError(f"min_gain must be in [0, 1), got {min_gain}")
    if search not in ("forward", "exhaustive"):
        raise ValueError(f"search must be 'forward' or 'exhaustive', got {search!r}")
    overlap = sorted(set(names) & set(always))
    if overlap:
        raise ValueError(f"parameters {overlap} are both always fitted and selectable")
    n = problem.reference_pairing.n_pairs
    folds = leave_out_folds(n, holdout, seed)
    limit = n - max(f.size for f in folds) - 1
    if max_params is not None:
        limit = min(limit, int(max_params))
    if len(always) > limit:
        raise ValueError(f"{len(always)} parameters always fitted, but folds of {n} modes with {holdout} held out "
                         f"carry at most {limit}")
    current = score_set(problem, tuple(always), folds, None, method)
    if search == "exhaustive":
        return _exhaustive(problem, names, tuple(always), folds, method, min_gain, limit, current, progress)
    path, tried, pool = [current], [], [x for x in names]
    stop = "every parameter selected"
    while pool:
        if len(current.names) + 1 > limit:
            stop = f"a fold's {n - max(f.size for f in folds)} training modes carry at most {limit} parameters"
            break
        steps = sorted((score_set(problem, current.names + (x,), folds, current.fit.theta, method) for x in pool),
                       key=lambda s: s.heldout_score)
        tried.append(tuple(steps))
        best = steps[0]
        if not best.heldout_score < (1.0 - min_gain) * current.heldout_score:
            stop = (f"no parameter lowers the held-out score {current.heldout_score:.4g} by {100 * min_gain:.0f} % "
                    f"(best: {best.names[-1]}, {best.heldout_score:.4g})")
            break
        current = best
        path.append(current)
        pool.remove(best.names[-1])
    return DeclaredSelection(current, tuple(path), tuple(tried), stop)


def _exhaustive(problem, names, always, folds, method, min_gain, limit, base, progress) -> DeclaredSelection:
    from itertools import combinations

    path, tried = [base], []
    chosen = base
    sizes = range(1, min(limit - len(always), len(names)) + 1)
    for size in sizes:
        sets = list(combinations(names, size))
        steps = sorted((score_set(problem, always + tuple(c), folds, None, method)
                        for c in (progress(sets) if progress is not None else sets)),
                       key=lambda st: st.heldout_score)
        tried.append(tuple(steps))
        path.append(steps[0])
        if steps[0].heldout_score < (1.0 - min_gain) * chosen.heldout_score:
            chosen = steps[0]
    stop = (f"sizes 1 to {sizes[-1] if len(sizes) else 0} tried; {len(chosen.names) - len(always)} parameter(s) "
            f"chosen: no larger set lowers its held-out score {chosen.heldout_score:.4g} by {100 * min_gain:.0f} %")
    return DeclaredSelection(chosen, tuple(path), tuple(tried), stop)
