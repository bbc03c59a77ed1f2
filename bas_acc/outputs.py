"""Output paths: checked before anything runs, never an input, never half a file that looks whole.

Every command that writes (``run --out``, ``export -o``, ``plot -o``, ``check
--junit``, ``batch -o``, ``robustness -o``) checks its target with
:func:`output_file` or :func:`output_folder` first, so an unwritable path, a
path under a file, or a path that is one of the command's inputs is one
:class:`ConfigError` line (exit 2) before any work starts; :func:`write_atomic`
then writes it whole or not at all.

What an existing target may be:

- a regular file: replaced whole (written under a temporary name beside it, renamed);
- a symlink: followed, its target written as above (the link stays a link);
- anything else (a device, a FIFO, ``/dev/stdout``): written through, opened and
  written in place, never renamed over or unlinked; or refused where the
  output needs a regular file (``through=False``: an MCAP log, which the writer
  seeks in);
- a file the user did not name (``export``'s ``run.events.csv`` beside ``-o
  run.csv``): must not exist (``named=False``); the command prints its path.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from bas_acc.errors import ConfigError

__all__ = ["output_file", "output_folder", "same_file", "write_atomic", "file_kind"]

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a folder"),
)


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` name the same file (hard links and symlinks included)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
    except OSError:
        pass
    return pa.resolve() == pb.resolve()


def file_kind(path: str | os.PathLike[str]) -> str | None:
    """What an existing ``path`` is if not a regular file (symlinks followed).

    ``"a character device"``, ``"a FIFO"``, ``"a folder"``, …; None for a regular
    file or a path that does not exist.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return next((text for test, text in _KINDS if test(mode)), "not a regular file")


def _make_folder(folder: Path, field: str, target: Path) -> None:
    """Create ``folder`` and its parents, or raise one line saying why not."""
    for parent in (folder, *folder.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(
                    f"{field} must be a path in a folder, got {field}='{target}' "
                    f"('{parent}' is a file)"
                )
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(
            f"{field} must be a writable path, got {field}='{target}' "
            f"(cannot create '{folder}': {exc.strerror or exc})"
        ) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(
            f"{field} must be a writable path, got {field}='{target}' "
            f"(no permission to write in '{folder}')"
        )


def output_file(
    path: str | os.PathLike[str],
    field: str,
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
    named: bool = True,
    through: bool = True,
    why: str = "",
    make_folder: bool = True,
) -> Path:
    """Check that ``path`` can be written as a file and is none of ``inputs``; make its folder.

    Raises :class:`ConfigError` naming ``field`` when ``path`` is a folder, lies
    under a file, cannot be created, or is the same file as one of ``inputs``;
    when it exists and ``named`` is false (a file the user did not name, which
    is never written over); when it exists, is not a regular file and
    ``through`` is false (``why`` says what needs a regular file). With
    ``make_folder`` false the folder is neither made nor checked (the writer opens
    the file itself and says why it cannot).
    """
    p = Path(path)
    for source in inputs:
        if same_file(p, source):
            raise ConfigError(
                f"{field} must not be an input file, got {field}='{p}' (the input "
                f"'{source}'); refusing to write over it"
            )
    kind = file_kind(p)
    if kind == "a folder":
        raise ConfigError(f"{field} must be a file path, got {field}='{p}' (a folder)")
    if not named and (p.exists() or p.is_symlink()):
        raise ConfigError(
            f"{field} must be a new file{why}, got {field}='{p}' (it exists, and a file "
            "not named on the command line is never written over)"
        )
    if kind is not None:
        if not through:
            raise ConfigError(
                f"{field} must be a regular file or a new path{why}, got {field}='{p}' ({kind})"
            )
        if not os.access(p, os.W_OK):
            raise ConfigError(f"{field} must be a writable path, got {field}='{p}' (read-only)")
        return p  # written through in place: its folder is not written
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(f"{field} must be a writable path, got {field}='{p}' (read-only)")
    if make_folder:
        real = Path(os.path.realpath(p)) if p.is_symlink() else p
        _make_folder(real.parent, field, p)
    return p


def output_folder(path: str | os.PathLike[str], field: str) -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; create it."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(
            f"{field} must be a folder, got {field}='{p}' ({file_kind(p) or 'a file'})"
        )
    _make_folder(p, field, p)
    return p


def write_atomic(
    path: str | os.PathLike[str],
    write: Callable[[Path], object],
    field: str = "out",
    errors: tuple[type[BaseException], ...] = (OSError,),
) -> Path:
    """Call ``write(target)`` so that ``path`` appears only once it is complete; return it.

    ``write`` always writes a regular file of ours: a temporary name in the
    folder of ``path`` (of its target, for a symlink), renamed over it when
    ``write`` returns, so a failure halfway (a full disk, a vanished folder)
    leaves ``path`` as it was and no partial file beside it. A target that
    exists and is not a regular file (a device, a FIFO, ``/dev/stdout``) is
    written through: the finished temporary file (in the system's temporary
    folder) is copied into it, opened in place; it is never renamed over or
    unlinked, whatever ``write`` does on failure (pyarrow's parquet writer
    deletes a path it failed to write). ``errors`` are the exceptions ``write``
    raises when the file cannot be written; they become one
    :class:`ConfigError` line naming ``field`` (``errors=()``: they propagate
    as they are; an ``OSError`` while copying through is always one line).
    """
    path = Path(path)
    if file_kind(path) is not None:
        _write_through(path, write, field, errors)
        return path
    final = Path(os.path.realpath(path)) if path.is_symlink() else path
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, final)
    except errors as exc:
        raise _cannot_write(field, path, exc) from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _write_through(
    path: Path,
    write: Callable[[Path], object],
    field: str,
    errors: tuple[type[BaseException], ...],
) -> None:
    """Write a temporary regular file, then copy it into the existing non-regular ``path``."""
    with tempfile.TemporaryDirectory(prefix="bas-acc-out-") as folder:
        tmp = Path(folder) / (path.name or "out")
        try:
            write(tmp)
        except errors as exc:
            raise _cannot_write(field, path, exc) from None
        try:
            with tmp.open("rb") as src, open(path, "wb") as dst:  # noqa: PTH123
                shutil.copyfileobj(src, dst)
        except OSError as exc:
            raise _cannot_write(field, path, exc) from None


def _cannot_write(field: str, path: Path, exc: BaseException) -> ConfigError:
    text = str(exc).splitlines()[0] if str(exc) else ""
    why = getattr(exc, "strerror", None) or text or type(exc).__name__
    return ConfigError(f"cannot write {field} '{path}': {why}")
