"""Designs that grow: which design a run gives a store that already holds one.

``uqbrake run SPEC --out DIR --n N`` on a store whose design has ``n`` rows:

* ``N > n``: the design grows and every record is kept: the sizes it grew through are recorded
  in the manifest (``design_sizes``), the new design is :func:`~uqbrake.inputs.design.grown_unit_design`
  of them (Sobol and Monte Carlo rows are nested; a Latin hypercube is augmented in the strata its
  points leave empty), and only the new rows are computed;
* ``N`` not given: the store keeps its size, or grows to the spec's ``study.n`` when that is
  larger (a resume never shrinks a store);
* ``N < n``, or a design that no longer reproduces (another uqbrake wrote it), would leave
  records outside the design ("orphaned"): refused with one line saying how many and what to do,
  unless ``--new-design`` asks for a fresh design of ``N`` rows (the orphaned records stay on
  disk, unused; rows whose key they share are not computed again).

A grid's size is fixed by its levels and never grows (:meth:`~uqbrake.study.spec.StudySpec.with_n`).
"""

from __future__ import annotations

from dataclasses import dataclass

from uqbrake.run.store import StoreError

__all__ = ["DesignPlan", "plan_design"]


@dataclass(frozen=True)
class DesignPlan:
    """The design one run writes to its store.

    Attributes
    ----------
    spec : StudySpec
        The spec with the design's size as ``n``.
    sizes : tuple of int
        The sizes the design grew through (the last one ``spec.n``).
    design : pandas.DataFrame
        The design table (:func:`~uqbrake.run.runner.design_table`).
    grown_from : int or None
        The store's design size before this run, when the design grew.
    n_orphaned : int
        Finished records of the store's design that are not in this one (only with ``new_design``).
    """

    spec: object
    sizes: tuple
    design: object
    grown_from: int | None = None
    n_orphaned: int = 0


def _sizes(stored: tuple, target: int, new_design: bool) -> tuple:
    if new_design or not stored:
        return (target,)
    if target >= stored[-1]:
        return stored if target == stored[-1] else (*stored, target)
    return (*(s for s in stored if s < target), target)


def plan_design(spec, table, manifest: dict | None, stored_design, done: set, *, n: int | None = None,
                new_design: bool = False, where: str = "the store") -> DesignPlan:
    """The design of a run on a store holding ``stored_design`` (``None``: a new store).

    Parameters
    ----------
    spec : StudySpec
    table : callable
        ``table(spec, sizes) -> DataFrame``: the design table of a spec grown through ``sizes``
        (:func:`uqbrake.run.runner.design_table` with the study's oracle, which decides the keys).
    manifest : dict or None
        The store's manifest (its ``design_sizes``; older stores have none: one size, their rows).
    stored_design : pandas.DataFrame or None
    done : set of str
        Keys of the store's finished records.
    n : int, optional
        The requested size (``--n``); default: the spec's ``n``, or the store's size if larger.
    new_design : bool
        Start a fresh design of the requested size, orphaning what it must.
    where : str
        The store's folder, for messages.

    Raises
    ------
    StoreError
        The run would orphan finished records and ``new_design`` is not set.
    """
    if stored_design is None:
        target = spec.n if n is None else int(n)
        s = spec.with_n(target)
        return DesignPlan(spec=s, sizes=(target,), design=table(s, (target,)))
    stored = tuple(int(k) for k in (manifest or {}).get("design_sizes") or (len(stored_design),))
    last = stored[-1]
    target = max(spec.n, last) if n is None else int(n)
    sizes = _sizes(stored, target, new_design)
    s = spec.with_n(target)
    design = table(s, sizes)
    old_keys = set(stored_design["key"])
    orphaned = (old_keys & set(done)) - set(design["key"])
    if orphaned and not new_design:
        k = len(orphaned)
        if target < last:
            why = f"--n {target} is smaller than the store's design of {last} rows"
            fix = f"use --n {last} or more to keep them"
        else:
            why = (f"its design of {last} rows does not reproduce from this spec and uqbrake (sizes "
                   f"{list(stored)}; written by another version?)")
            fix = "use another --out folder"
        raise StoreError(f"{where}: {why}: {k} finished record{'s' if k != 1 else ''} would fall outside the "
                         f"design; {fix}, or pass --new-design to start a new design here (those records stay "
                         f"on disk, unused)")
    grown = last if target > last and not new_design else None
    return DesignPlan(spec=s, sizes=sizes, design=design, grown_from=grown, n_orphaned=len(orphaned))
