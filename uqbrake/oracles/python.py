"""The ``python`` oracle: a user's function ``"package.module:name"``.

``[oracle]`` keys: ``function = "package.module:callable"``. The function returns a
:class:`oracle.cea.CEAResult`, or ``(M, C, K)``, then solved by the dense CEA. It may take a
``[roughness]`` table and the LuGre friction law (their parameters are passed through).
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from uqbrake.oracles.base import OracleTable, OracleUnavailable, dense_cea

__all__ = ["PythonOracle", "parse_python", "build_python"]


@dataclass(frozen=True)
class PythonOracle:
    """A user function ``"package.module:name"`` returning a ``CEAResult`` or ``(M, C, K)``
    (then solved by the dense CEA). It is called as ``fn(params, seed=seed)`` when it accepts
    ``seed``, else ``fn(params)``.

    Parameters
    ----------
    function : str
        ``"package.module:name"``.
    band : tuple (fmin, fmax or None) [Hz]
    observation_dofs : "all", ("step", k) or tuple of int
        Used for ``(M, C, K)`` results only.
    """

    function: str
    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def resolve(self) -> Callable:
        """Import the function; ``OracleUnavailable`` with the reason if it cannot be found."""
        module, _, attr = self.function.partition(":")
        try:
            fn = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise OracleUnavailable(f"oracle function {self.function!r} cannot be imported: {exc}") from None
        if not callable(fn):
            raise OracleUnavailable(f"oracle function {self.function!r} is not callable")
        return fn

    def __call__(self, params: Mapping[str, float], seed=None):
        from oracle.cea import CEAResult

        fn = self.resolve()
        takes_seed = "seed" in inspect.signature(fn).parameters
        out = fn(dict(params), seed=seed) if takes_seed else fn(dict(params))
        if isinstance(out, CEAResult):
            return out
        M, C, K = out
        return dense_cea(M, C, K, self.band, self.observation_dofs)


def parse_python(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``python`` -> options ``{"function": "package.module:callable"}``."""
    fn = t.reader.get(t.table, "function", "oracle", "str",
                      check=lambda v: v.count(":") == 1 and all(p.strip() for p in v.split(":")),
                      expect="'package.module:callable'")
    return {"function": fn}, t.base_dir


def build_python(spec) -> PythonOracle:
    """The ``python`` oracle of a validated study spec; its function is imported once here.

    Raises
    ------
    OracleUnavailable
        The function cannot be imported or is not callable.
    """
    oracle = PythonOracle(function=spec.oracle.options["function"], band=tuple(spec.band),
                          observation_dofs=spec.output.observation_dofs)
    oracle.resolve()
    return oracle
