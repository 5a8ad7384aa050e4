"""One entry point for CEA: :func:`solve_cea` dispatches on ``method``."""

from __future__ import annotations

from oracle.cea.dense import MAX_DENSE_DOF, solve_dense
from oracle.cea.full import solve_full
from oracle.cea.projection import solve_projection
from oracle.cea.qep import as_qep
from oracle.cea.result import CEAResult

__all__ = ["solve_cea", "METHODS"]

METHODS = ("auto", "dense", "full", "projection")


def solve_cea(M, C, K, *, method: str = "auto", fmin: float = 0.0, fmax: float | None = None,
              n_modes: int | None = None, seed=0, observation_dofs=None, **options) -> CEAResult:
    """Complex eigenvalue analysis of :math:`(\\lambda^2M + \\lambda C + K)x = 0`.

    Parameters
    ----------
    M, C, K : sparse or array_like, shape (n, n)
    method : {"auto", "dense", "full", "projection"}
        ``"auto"``: dense up to 400 DOFs, else full-space (needs ``fmax``).
    fmin, fmax : float [Hz]
        Band of returned eigenvalues (``fmax`` required for ``"full"``).
    n_modes : int, optional
        Real-mode cut-off of the projection method (required there unless ``basis`` is given).
    seed : int or Generator
        Arnoldi start vectors of the full-space method.
    observation_dofs : array_like of int, optional
    **options
        Passed on to the chosen solver (e.g. ``enrich``, ``basis``, ``band_width_hz``).

    Returns
    -------
    CEAResult
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if fmax is not None and fmax <= fmin:
        raise ValueError(f"need fmax > fmin, got fmin={fmin} Hz, fmax={fmax} Hz")
    if fmin < 0:
        raise ValueError(f"fmin must be >= 0 Hz, got {fmin}")
    qep = as_qep(M, C, K)
    if method == "auto":
        method = "dense" if qep.n <= 400 or fmax is None else "full"
    if method == "dense":
        if qep.n > MAX_DENSE_DOF:
            raise ValueError(f"dense method refused for {qep.n} DOFs (limit {MAX_DENSE_DOF})")
        return solve_dense(qep, None, None, fmin=fmin, fmax=fmax, observation_dofs=observation_dofs,
                           **options)
    if method == "full":
        if fmax is None:
            raise ValueError("method 'full' needs fmax [Hz] (the top of the band to search)")
        return solve_full(qep, None, None, fmin=fmin, fmax=fmax, seed=seed,
                          observation_dofs=observation_dofs, **options)
    return solve_projection(qep, None, None, n_modes=n_modes, fmin=fmin, fmax=fmax,
                            observation_dofs=observation_dofs, **options)
