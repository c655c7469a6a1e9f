"""Output locations (:func:`slug`, :func:`default_out`) and the staging of outputs (:class:`_Staging`)."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import sys
import tempfile
import tomllib
from pathlib import Path

from shoal.cli.common import RESULT_FILES, SLUG_LIMIT, _say
from shoal.cli.interrupts import _checkpoint, _deferred, _Interrupt, os_problem
from shoal.errors import OutputError, ShoalError, one_line
from shoal.files import write_atomic

# -- output locations ---------------------------------------------------------------------------


def slug(name: str, limit: int = SLUG_LIMIT) -> str:
    """A safe folder name made from ``name``: ASCII letters, digits and ``-_.``, no leading dot.

    Every other run of characters (path separators, spaces, control characters) becomes one
    ``_``; the result is at most ``limit`` characters and never ``""``, ``.`` or ``..``.
    """
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).lstrip(".")[:limit]
    return s or "scenario"


def _number(value: float) -> str:
    return format(value, "g").replace("+", "")


def default_out(name: str, duration: float | None = None, dt: float | None = None, sets: list[str] = ()) -> Path:
    """``runs/<slug of the name>``, with the command-line overrides in the folder name.

    ``shoal run paper --duration 100`` writes ``runs/paper-duration100``, so a run with overrides
    never lands on the folder of the scenario as written; each ``--set KEY=VALUE`` (``sets``, as
    given) adds ``-KEY_VALUE`` (``--set simulation.solver=dopri5``: ``runs/paper-simulation.solver_dopri5``).
    """
    suffix = "".join(f"-{key}{_number(v)}" for key, v in (("duration", duration), ("dt", dt)) if v is not None)
    suffix += "".join(f"-{option.strip()}" for option in sets)
    return Path("runs") / slug(slug(name) + suffix)


def _previous_scenario(out: Path) -> str | None:
    """The scenario name of a Shoal result already in ``out``; ``""`` if it cannot be read; None if none."""
    from shoal.scenario.loader import read_source

    if not any((out / name).exists() for name in RESULT_FILES):
        return None
    try:
        name = tomllib.loads(read_source(out / "scenario.toml")[0]).get("name")
    except (ShoalError, ValueError):
        return ""
    return name if isinstance(name, str) else ""


def _check_out_path(out: Path) -> None:
    """Refuse an ``--out`` the file system cannot name (a name over 255 bytes, a path over PATH_MAX)
    before anything runs: said as such, not as a missing folder or a bug."""
    try:
        os.stat(out)
    except OSError as exc:
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return
        raise OutputError(os_problem(exc, f"--out {out}") or f"--out {out}: {exc.strerror or exc}") from None


def _refuse_other_scenario(out: Path, name: str, force: bool) -> None:
    """Refuse to replace the result of a differently named scenario unless ``--force``."""
    _check_out_path(out)
    if force or not out.is_dir():
        return
    previous = _previous_scenario(out)
    if previous is None or previous == name:
        return
    what = f"scenario '{previous}'" if previous else "another scenario (its scenario.toml cannot be read)"
    raise OutputError(
        f"--out {out} holds the result of {what}, not '{name}'; give another --out or pass --force to replace it"
    )


class _Staging:
    """Outputs built in a temporary sibling folder of ``out`` and swapped in as a whole.

    :meth:`open` creates the staging folder (and the missing parents of ``out``), proving the place
    writable before anything runs. :meth:`publish` moves the staged files into ``out``: a new
    ``out`` is the staging folder renamed; an existing one gets exactly the staged files, each older
    file moved aside first and put back if anything fails (or an interruption arrived), so ``out``
    ends either as it was or with the new files. :meth:`discard` removes everything it created.
    """

    def __init__(self, out: Path):
        self.out = out
        self.abs = Path(os.path.abspath(out))
        self.dir: Path | None = None
        self.created: list[Path] = []  # parents of out this run created

    def _oserror(self, exc: OSError, what: str = "cannot write there", fix: str = "choose a writable folder"):
        return OutputError(one_line(f"--out {self.out}: {what} ({exc.strerror or exc}); {fix}"))

    def open(self) -> Path:
        _check_out_path(self.out)
        if self.abs.exists() and not self.abs.is_dir():
            raise OutputError(f"--out {self.out}: exists and is not a folder; choose a folder path")
        try:
            missing, p = [], self.abs.parent
            while not p.exists():
                missing.append(p)
                p = p.parent
            if not p.is_dir():
                raise OutputError(
                    f"--out {self.out}: cannot write there ({p} is not a folder); choose a writable folder"
                )
            for d in reversed(missing):
                d.mkdir()
                self.created.append(d)
            if self.abs.exists() and not os.access(self.abs, os.W_OK | os.X_OK):
                # Its files are replaced in place. (Asked, not probed: a run that fails or is
                # interrupted leaves even the folder's modification time as it was.)
                raise PermissionError(13, "Permission denied")
            try:
                self.dir = Path(tempfile.mkdtemp(prefix=f".{self.abs.name or 'out'}.shoal-", dir=self.abs.parent))
            except OSError:
                if not self.abs.exists():
                    raise
                self.dir = Path(tempfile.mkdtemp(prefix=".shoal-staging-", dir=self.abs))
            _STAGED[self.dir] = self.out
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.dir, 0o777 & ~umask)  # mkdtemp's 0700 would make a new --out private
        except OutputError:  # already says what is wrong (and is an OSError too: not wrapped again)
            self.discard()
            raise
        except OSError as exc:
            self.discard()
            raise self._oserror(exc) from None
        except BaseException:
            self.discard()
            raise
        return self.dir

    def discard(self) -> None:
        with _deferred():
            if self.dir is not None:
                shutil.rmtree(self.dir, ignore_errors=True)
                _STAGED.pop(self.dir, None)
                self.dir = None
            for d in reversed(self.created):
                with contextlib.suppress(OSError):
                    d.rmdir()  # only if still empty
            self.created = []

    def publish(self, files: list[str], stale: list[str] = ()) -> tuple[list[str], list[str]]:
        """Swap ``files`` (paths relative to the staging folder) into ``out``; remove ``stale`` ones.

        Returns ``(replaced, removed)``: the files of ``out`` that were overwritten, and the stale
        files removed. An interruption that arrives meanwhile is held, then undoes the swap.
        """
        assert self.dir is not None
        with _deferred():
            if not self.abs.exists():
                try:
                    os.rename(self.dir, self.abs)
                except OSError as exc:
                    raise self._oserror(exc) from None
                _STAGED.pop(self.dir, None)
                self.dir = None
                if _Interrupt.seen:  # held while renaming: undo it (discard then removes created parents)
                    shutil.rmtree(self.abs, ignore_errors=True)
                    raise KeyboardInterrupt
                self.created = []
                return [], []
            aside = Path(tempfile.mkdtemp(prefix=".replaced-", dir=self.dir))
            done: list[tuple[Path, Path | None]] = []  # (target, its older version moved aside)
            new_dirs: list[Path] = []
            replaced, removed = [], []
            try:
                for rel in files:
                    target = self.abs / rel
                    for parent in reversed(target.relative_to(self.abs).parents[:-1]):
                        d = self.abs / parent
                        if not d.is_dir():
                            d.mkdir()
                            new_dirs.append(d)
                    old = None
                    if target.is_dir() and not target.is_symlink():
                        raise IsADirectoryError(21, f"{rel} is a folder, not a file Shoal wrote")
                    if target.exists() or target.is_symlink():
                        old = aside / f"{len(done)}"
                        os.replace(target, old)
                        replaced.append(rel)
                    done.append((target, old))
                    os.replace(self.dir / rel, target)
                for rel in stale:
                    target = self.abs / rel
                    if target.is_file() and rel not in files:
                        old = aside / f"{len(done)}"
                        os.replace(target, old)
                        done.append((target, old))
                        removed.append(rel)
                if _Interrupt.seen:
                    raise KeyboardInterrupt
            except BaseException as exc:
                stuck = False
                for target, old in reversed(done):
                    try:
                        if old is None:
                            target.unlink()
                        else:
                            os.replace(old, target)
                    except OSError:
                        stuck = stuck or old is not None
                for d in reversed(new_dirs):
                    with contextlib.suppress(OSError):
                        d.rmdir()
                if stuck:  # an older file could not be put back: keep it where it is, and say where
                    _STAGED.pop(self.dir, None)
                    self.dir = None
                    raise OutputError(
                        one_line(f"--out {self.out}: cannot replace the outputs; earlier files are kept in {aside}")
                    ) from None
                if isinstance(exc, OSError):
                    raise self._oserror(
                        exc,
                        "cannot replace the outputs, left as they were",
                        "make room for them or choose another --out",
                    ) from None
                raise
            self.discard()
            return replaced, removed


#: Each open staging folder, and the --out its files are for (:func:`shown`).
_STAGED: dict[Path, Path] = {}


def shown(path: Path) -> Path:
    """``path`` as the user will know it: a file in a staging folder named where it goes in ``--out``."""
    path = Path(path)
    for staging, out in _STAGED.items():
        if path == staging or staging in path.parents:
            return out / path.relative_to(staging)
    return path


def write_failed(exc: OSError, path: Path, what: str | None = None) -> OutputError:
    """The error for an output that could not be written: the file (as it would be in ``--out``), the
    cause and the remedy. The run fails (its --out is left as it was): an output it promises is missing."""
    name = shown(path)
    out = next((o for s, o in _STAGED.items() if s == Path(path) or s in Path(path).parents), None)
    kept = f"; --out {out} is left as it was" if out is not None else ""
    what = f"cannot write {what or name}"
    message = os_problem(exc, what)
    if message is None:
        message = f"{what}: {exc.strerror or exc}; make room for it or choose another --out"
    return OutputError(one_line(message + kept))


#: Free space (beyond 4x the Result's arrays) under which result.nc is built in memory first.
_TIGHT_MARGIN = 64 * 2**20


def _result_on_a_full_disk(ds, path: Path, free: int) -> None:
    """Write result.nc where the disk is nearly full: the file is built in memory, refused if
    it is larger than the free space, and written by plain file I/O, so that a disk that fills fails
    as one OSError (ENOSPC). HDF5 writing to a disk that fills under it prints tracebacks and can
    crash the interpreter (a segmentation fault, leaving the staging folder behind)."""
    from shoal.sim.result import _no_distributed_scheduler

    with _no_distributed_scheduler():
        data = ds.to_netcdf(engine="h5netcdf")
    if len(data) > free:
        raise OSError(errno.ENOSPC, f"result.nc needs {len(data) / 2**20:.3g} MiB, {free / 2**20:.3g} MiB are free")
    write_atomic(path, lambda tmp: tmp.write_bytes(data))


def _stage_result(folder: Path, sc, ds, metrics: dict, scenario_toml: str) -> list[str]:
    from shoal.sim import result as result_mod

    try:
        folder.mkdir(exist_ok=True)
        free = shutil.disk_usage(folder).free
    except OSError as exc:
        raise write_failed(exc, folder) from None
    tight = free < 4 * int(ds.nbytes) + _TIGHT_MARGIN

    def write_result(path):
        return _result_on_a_full_disk(ds, path, free) if tight else result_mod.save(ds, path)
    writers = (
        ("result.nc", write_result),
        ("metrics.json", lambda path: path.write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")),
        ("scenario.toml", lambda path: path.write_text(scenario_toml, encoding="utf-8")),
    )
    for name, write in writers:
        try:
            write(folder / name)
        except OSError as exc:
            if isinstance(exc, OutputError) and isinstance(exc.__context__, OSError):
                exc = exc.__context__  # (shoal.sim.result.save's, naming the staging folder): the cause
            raise write_failed(exc, folder / name) from None
    _checkpoint()
    return list(RESULT_FILES)


def _note(text: str) -> None:
    """One line ``note: ...`` on stderr: something the user should know that did not stop the command."""
    sys.stderr.write(f"note: {one_line(text)}\n")
    sys.stderr.flush()


def _report(replaced: list[str], removed: list[str], out: Path, notes: list[str]) -> None:
    if replaced:
        _say(f"replaced in {out}: {', '.join(replaced)}")
    if removed:
        _say(f"removed from {out} (stale figures of an earlier result): {', '.join(removed)}")
    for note in notes:
        sys.stderr.write(f"note: {one_line(note)}\n")
