"""The ``external`` oracle: the user's own solver, run once per realisation, writes the matrices.

``[oracle]`` keys::

    name = "external"
    template = "job_template.inp"     # text file, relative to the spec; {name} placeholders
    command = ["python", "solver.py", "{input}", "--out", "{workdir}"]   # argv, no shell
    timeout_s = 600                   # optional (default 600 s)
    workdir = "ext-runs"              # optional; default: a temporary folder per realisation
    keep = "failed"                   # optional: "none" | "failed" (default) | "all"
    method = "dense"                  # as in the matrices oracle, and solver = {...}
    M = [{ file = "M.mtx" }]          # the files the solver writes, relative to {workdir}
    K = [{ file = "K.mtx" }, { file = "Kf.mtx", scale = "mu" }]
    C = [{ file = "C.mtx" }]          # optional

Per realisation the oracle makes a fresh folder (``WORKDIR/IIIIII-KEY12``: the design index and
the first 12 digits of the record key; or a temporary folder), writes the template there with
its placeholders filled (``str.format`` rules, ``{{``/``}}`` for literal braces): every declared
parameter, fixed or uncertain, as a float (``{mu}`` writes ``repr(mu)``, exact to the last bit;
``{mu:.3e}`` and other format specs work too), ``{index}``, ``{key}`` and ``{workdir}``. The
command's arguments take the same placeholders and ``{input}`` (the filled template's path); an
argument without placeholders that names an existing file relative to the spec's folder (a
solver script) is made absolute, and the program itself is otherwise looked up on ``PATH``.
The command runs in the folder with its output captured (kept as ``command.stdout`` and
``command.stderr``); then the matrix files are read (:func:`oracle.matrix_io.read_matrix`),
summed with their scales and solved exactly as the ``matrices`` oracle does
(:func:`uqbrake.oracles.matrices.solve_matrices`).

The solver is assumed deterministic: the oracle does not use the realisation's seed (record keys
leave it out; an Arnoldi start vector is the fixed seed 0). ``timeout_s``, ``workdir`` and
``keep`` say how to run, not what: they are left out of the record keys and the study hash
(:attr:`uqbrake.oracles.registry.OracleKind.run_only`), so raising a timeout and rerunning retries
only the failed realisations. The template's and the solver script's SHA-256 are in the hash.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import signal
import string
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Mapping

from uqbrake.errors import SpecError
from uqbrake.inputs.tables import file_sha256
from uqbrake.oracles.base import OracleTable
from uqbrake.oracles.matrices import (MATRIX_TERMS, assemble_terms, parse_solver_options, parse_term_tables,
                                      solve_matrices)

__all__ = ["ExternalOracle", "ExternalSolverError", "parse_external", "build_external", "template_fields",
           "EXTERNAL_KEYS", "RUN_ONLY_KEYS", "KEEP_CHOICES", "REALISATION_FIELDS", "DEFAULT_TIMEOUT_S"]

#: ``[oracle]`` keys of ``external`` besides ``name``.
EXTERNAL_KEYS = ("template", "command", "timeout_s", "workdir", "keep", "method", "solver", *MATRIX_TERMS)

#: Keys that say how to run, not what: out of the record keys and the study hash.
RUN_ONLY_KEYS = ("timeout_s", "workdir", "keep")

#: ``keep`` values: which realisation folders stay after the call.
KEEP_CHOICES = ("none", "failed", "all")

#: Placeholders of the template besides the parameters (the command takes ``input`` too).
REALISATION_FIELDS = ("index", "key", "workdir")

#: Default of ``timeout_s`` [s].
DEFAULT_TIMEOUT_S = 600.0

#: Characters of the last stderr line an error message quotes.
_MAX_LINE = 300


class ExternalSolverError(RuntimeError):
    """The external solver failed for one realisation: it exited non-zero, timed out, could not be
    started, or its matrices are missing, unreadable or unsolvable. The message is one line."""


def template_fields(text: str) -> set:
    """The placeholder names of a ``str.format`` template (``{mu:.3e}`` -> ``mu``; a positional
    ``{}`` or ``{0}`` gives ``""`` or ``"0"``).

    Raises
    ------
    ValueError
        Unmatched braces (a literal brace is written ``{{`` or ``}}``).
    """
    names = set()
    for _, name, spec, _ in string.Formatter().parse(text):
        if name is None:
            continue
        names.add(re.split(r"[.\[]", name, maxsplit=1)[0])
        if spec:
            names |= template_fields(spec)
    return names


def _last_line(data: bytes | None) -> str:
    lines = [ln.strip() for ln in (data or b"").decode("utf-8", "replace").splitlines() if ln.strip()]
    if not lines:
        return "(stderr empty)"
    line = lines[-1]
    return line if len(line) <= _MAX_LINE else line[:_MAX_LINE] + "..."


def _kill(proc: subprocess.Popen) -> None:
    """Kill the command and whatever it started (its own process group)."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(proc.pid, signal.SIGKILL)
        else:  # pragma: no cover - Windows
            proc.kill()
    except (ProcessLookupError, PermissionError):
        pass


@dataclass(frozen=True)
class ExternalOracle:
    """An external solver run per realisation (module docstring); picklable, plain data only.

    Parameters
    ----------
    template_text : str
        The template, read and checked at load time.
    input_name : str
        File name of the filled template in the realisation's folder.
    command : tuple of str
        argv with placeholders (module docstring).
    timeout_s : float [s]
    workdir : str or None
        Absolute folder of the realisation folders; ``None``: a temporary folder each.
    keep : {"none", "failed", "all"}
    terms : dict {"M", "C", "K"} -> tuple of (file relative to the realisation folder, scale)
    method : {"dense", "full", "projection"}
    solver : dict
        Extra keyword arguments of ``solve_cea``.
    band : tuple (fmin, fmax or None) [Hz]
    observation_dofs : "all", ("step", k) or tuple of int
    """

    #: The runner passes ``index`` and ``key`` of the realisation (see ``uqbrake.run.runner``).
    takes_realisation: ClassVar[bool] = True

    template_text: str
    input_name: str
    command: tuple
    timeout_s: float = DEFAULT_TIMEOUT_S
    workdir: str | None = None
    keep: str = "failed"
    terms: dict = field(default_factory=dict)
    method: str = "full"
    solver: dict = field(default_factory=dict)
    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def __call__(self, params: Mapping[str, float], seed=None, *, index: int | None = None,
                 key: str | None = None):
        """Run the solver for ``params`` and solve its matrices.

        Parameters
        ----------
        params : dict str -> float
            Every declared parameter, fixed and uncertain.
        seed : numpy.random.SeedSequence, optional
            Not used for the result; gives ``index`` (its spawn key) when ``index`` is not passed.
        index : int, optional
            Design row (``{index}``, the folder name).
        key : str, optional
            Record key (``{key}``); default: a hash of ``params``.

        Returns
        -------
        CEAResult
            With diagnostics ``external_exit_status``, ``n_dof``, ``t_external_command_s`` and
            ``t_external_read_s`` [s] added.

        Raises
        ------
        ExternalSolverError
            One line: what failed, and where the realisation's folder was kept.
        """
        if index is None:
            spawn = getattr(seed, "spawn_key", ())
            index = int(spawn[0]) if spawn else 0
        if key is None:
            text = ",".join(f"{k}={float(v).hex()}" for k, v in sorted(params.items()))
            key = hashlib.sha256(text.encode()).hexdigest()[:32]
        folder = self._make_folder(int(index), str(key))
        try:
            res = self._run_in(folder, params, int(index), str(key))
        except ExternalSolverError as exc:
            kept = self.keep in ("failed", "all")
            if not kept:
                shutil.rmtree(folder, ignore_errors=True)
            where = f"workdir kept at {folder}" if kept else "workdir removed (keep = 'none')"
            raise ExternalSolverError(f"{exc}; {where}") from None
        if self.keep != "all":
            shutil.rmtree(folder, ignore_errors=True)
        return res

    def _make_folder(self, index: int, key: str) -> Path:
        if self.workdir is None:
            return Path(tempfile.mkdtemp(prefix=f"uqbrake-external-{index:06d}-"))
        folder = Path(self.workdir) / f"{index:06d}-{key[:12]}"
        if folder.exists():  # an earlier attempt's folder
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        return folder

    def _run_in(self, folder: Path, params: Mapping[str, float], index: int, key: str):
        values = {**{k: float(v) for k, v in params.items()}, "index": index, "key": key, "workdir": str(folder)}
        inp = folder / self.input_name
        inp.write_text(self.template_text.format_map(values), encoding="utf-8")
        argv = [a.format_map({**values, "input": str(inp)}) for a in self.command]
        t0 = time.perf_counter()
        rc, err = self._execute(argv, folder)
        wall = time.perf_counter() - t0
        if rc != 0:
            raise ExternalSolverError(f"command exited {rc} after {wall:.1f} s; last stderr line: {_last_line(err)}")
        t1 = time.perf_counter()
        paths = self._check_outputs(folder, wall)
        from oracle.matrix_io import MatrixInputError, read_matrix

        try:
            M, C, K = assemble_terms(paths, params, read=read_matrix)
        except MatrixInputError as exc:
            raise ExternalSolverError(" ".join(str(exc).split())) from None
        t_read = time.perf_counter() - t1
        try:
            res = solve_matrices(M, C, K, method=self.method, solver=self.solver, band=self.band,
                                 observation_dofs=self.observation_dofs, seed=None)
        except Exception as exc:  # a solver failure on the matrices is the realisation's failure
            raise ExternalSolverError(f"CEA of the solver's matrices failed: {type(exc).__name__}: "
                                      f"{' '.join(str(exc).split())}") from None
        diag = {**res.diagnostics, "external_exit_status": int(rc), "n_dof": int(M.shape[0]),
                "t_external_command_s": wall, "t_external_read_s": t_read}
        return dataclasses.replace(res, diagnostics=diag)

    def _execute(self, argv: list, folder: Path) -> tuple:
        """Run ``argv`` in ``folder``: ``subprocess.run(argv, cwd=folder, timeout=..., capture_output=True)``,
        except that the command gets a process group of its own, killed as a whole on a timeout or an
        interrupt (so a solver's child processes do not outlive it)."""
        try:
            proc = subprocess.Popen(argv, cwd=folder, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, start_new_session=True)
        except OSError as exc:
            raise ExternalSolverError(f"command {argv[0]!r} could not be started ({exc.strerror or exc}); "
                                      "expected a program on PATH or a path relative to the spec") from None
        try:
            out, err = proc.communicate(timeout=self.timeout_s)
        except subprocess.TimeoutExpired:
            _kill(proc)
            out, err = proc.communicate()
            self._save_output(folder, out, err)
            raise ExternalSolverError(f"command timed out after {self.timeout_s:g} s (oracle.timeout_s) and was "
                                      f"killed; last stderr line: {_last_line(err)}") from None
        except BaseException:
            _kill(proc)
            proc.wait()
            raise
        self._save_output(folder, out, err)
        return proc.returncode, err

    @staticmethod
    def _save_output(folder: Path, out: bytes | None, err: bytes | None) -> None:
        (folder / "command.stdout").write_bytes(out or b"")
        (folder / "command.stderr").write_bytes(err or b"")

    def _check_outputs(self, folder: Path, wall: float) -> dict:
        """The terms with absolute paths; every file present and all of one square shape."""
        from oracle.matrix_io import MatrixInputError, matrix_header

        paths: dict = {}
        first = None
        for term in MATRIX_TERMS:
            entries = []
            for i, (fname, scale) in enumerate(self.terms.get(term, ())):
                where = f"oracle.{term}[{i}].file"
                path = folder / fname
                if not path.is_file():
                    raise ExternalSolverError(f"command exited 0 after {wall:.1f} s but wrote no {fname} ({where})")
                try:
                    shape = matrix_header(path).shape
                except MatrixInputError as exc:
                    raise ExternalSolverError(f"{where}: {' '.join(str(exc).split())}") from None
                if first is None:
                    first = (where, fname, shape)
                elif shape != first[2]:
                    raise ExternalSolverError(f"{where} {fname}: shape {shape[0]} x {shape[1]}; expected "
                                              f"{first[2][0]} x {first[2][1]} like {first[0]} {first[1]}")
                entries.append((str(path), scale))
            paths[term] = tuple(entries)
        return paths


# --- the [oracle] table ----------------------------------------------------------------------
def _check_placeholders(t: OracleTable, where: str, shown, text: str, known: list) -> set:
    """The parameter names ``text`` uses; ``SpecError`` for bad braces or unknown placeholders."""
    r = t.reader
    try:
        names = template_fields(text)
    except ValueError as exc:
        raise r.fail(where, shown, f"a str.format template, a literal brace written {{{{ or }}}} ({exc})") from None
    unknown = sorted(names - set(known))
    if unknown:
        raise r.fail(where, shown, f"placeholders among {known}; unknown {unknown}")
    trial = {**{k: 0.5 for k in t.names}, "index": 0, "key": "0" * 32, "workdir": "w", "input": "w/x"}
    try:
        text.format_map(trial)
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
        raise r.fail(where, shown, f"a str.format template of floats and strings ({type(exc).__name__}: {exc})") \
            from None
    return names & set(t.names)


def _parse_template(t: OracleTable) -> tuple[dict, set]:
    r = t.reader
    fname = r.get(t.table, "template", "oracle", "str", expect="the template file of the solver's input")
    path = Path(t.base_dir) / fname
    if not path.is_file():
        raise r.fail("oracle.template", fname, f"an existing file (tried {path.resolve()})")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise r.fail("oracle.template", fname, f"a readable UTF-8 text file ({exc})") from None
    known = sorted(t.names) + list(REALISATION_FIELDS)
    used = _check_placeholders(t, "oracle.template", fname, text, known)
    return {"template": fname, "template_sha256": file_sha256(path)}, used


def _parse_command(t: OracleTable) -> tuple[dict, set]:
    r = t.reader
    argv = r.get(t.table, "command", "oracle", "list",
                 check=lambda v: bool(v) and all(isinstance(a, str) and a for a in v),
                 expect="a non-empty list of non-empty strings (argv, no shell), e.g. "
                        "['python', 'solver.py', '{input}']")
    known = sorted(t.names) + list(REALISATION_FIELDS) + ["input"]
    used: set = set()
    hashes = {}
    for i, a in enumerate(argv):
        used |= _check_placeholders(t, f"oracle.command[{i}]", a, a, known)
        if _is_spec_file(t.base_dir, a):
            hashes[a] = file_sha256(Path(t.base_dir) / a)
    return {"command": list(argv), "command_sha256": hashes}, used


def _is_spec_file(base_dir, arg: str) -> bool:
    """Whether a command argument names an existing file relative to the spec's folder."""
    return "{" not in arg and not os.path.isabs(arg) and (Path(base_dir) / arg).is_file()


def _parse_run_settings(t: OracleTable) -> dict:
    r, tab = t.reader, t.table
    timeout = r.get(tab, "timeout_s", "oracle", "number", default=DEFAULT_TIMEOUT_S, check=lambda v: v > 0,
                    expect="a number of seconds > 0")
    folder = r.get(tab, "workdir", "oracle", "str", default=None, check=bool,
                   expect="a folder for the realisation folders (created when missing)")
    if folder is not None and (Path(t.base_dir) / folder).exists() and not (Path(t.base_dir) / folder).is_dir():
        raise r.fail("oracle.workdir", folder, "a folder (or a path where one can be made), not a file")
    keep = r.get(tab, "keep", "oracle", "str", default="failed", check=lambda v: v in KEEP_CHOICES,
                 expect=f"one of {list(KEEP_CHOICES)}")
    return {"timeout_s": float(timeout), "workdir": folder, "keep": keep}


def _check_output_files(t: OracleTable, terms: dict) -> None:
    from oracle.matrix_io import SUFFIXES  # scipy only for matrix specs

    for term in MATRIX_TERMS:
        for i, e in enumerate(terms[term]):
            f = e["file"]
            p = Path(f)
            if p.is_absolute() or ".." in p.parts or "{" in f:
                raise t.reader.fail(f"oracle.{term}[{i}].file", f,
                                    "a file name relative to the realisation's {workdir}, without '..' or placeholders")
            if not f.lower().endswith(SUFFIXES):
                raise t.reader.fail(f"oracle.{term}[{i}].file", f, f"a matrix file ending in one of {list(SUFFIXES)}")


def parse_external(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``external`` (module docstring) -> its options; paths refer to the spec's folder.

    Raises
    ------
    SpecError
        One line naming the key: a missing template, bad braces, a placeholder that is neither a
        parameter nor ``index``, ``key``, ``workdir`` (``input`` in the command), a parameter named
        like one of those, a parameter used nowhere, bad terms, settings or run settings.
    """
    clash = sorted(t.names & {*REALISATION_FIELDS, "input"})
    if clash:
        raise t.reader.fail("parameters", clash, f"parameter names other than {[*REALISATION_FIELDS, 'input']} "
                                                 "(placeholders of the external oracle)")
    template, used_t = _parse_template(t)
    command, used_c = _parse_command(t)
    run = _parse_run_settings(t)
    terms, used_s = parse_term_tables(t)
    _check_output_files(t, terms)
    unused = sorted(t.names - used_t - used_c - used_s)
    if unused:
        raise t.reader.fail("parameters", unused, "every declared parameter to appear in oracle.template, "
                                                  "oracle.command or an oracle.M/C/K scale")
    return {**template, **command, **run, **parse_solver_options(t), **terms}, Path(t.base_dir)


def build_external(spec) -> ExternalOracle:
    """The ``external`` oracle of a validated study spec (template read, paths made absolute).

    Raises
    ------
    SpecError
        The template is gone or changed since the spec was loaded.
    """
    o, base = spec.oracle.options, Path(spec.oracle.base_dir)
    template = base / o["template"]
    if not template.is_file() or file_sha256(template) != o["template_sha256"]:
        raise SpecError(f"{spec.source_path or spec.name}: oracle.template: expected the file {template} as "
                        "checked when the spec was loaded, got a missing or changed file; load the spec again")
    argv = tuple(str((base / a).resolve()) if _is_spec_file(base, a) else a for a in o["command"])
    workdir = None if o.get("workdir") is None else str((base / o["workdir"]).resolve())
    terms = {t: tuple((e["file"], e["scale"]) for e in o.get(t, ())) for t in MATRIX_TERMS}
    return ExternalOracle(template_text=template.read_text(encoding="utf-8"), input_name=template.name,
                          command=argv, timeout_s=float(o.get("timeout_s", DEFAULT_TIMEOUT_S)), workdir=workdir,
                          keep=o.get("keep", "failed"), terms=terms, method=o["method"], solver=dict(o["solver"]),
                          band=tuple(spec.band), observation_dofs=spec.output.observation_dofs)
