"""Writing the files of a command without ever losing or corrupting a user's file.

Every command that writes files (``cablers paper``, ``run``, ``convergence``, ``parking``, ``sweep``,
``optimize``, and the library functions behind them) goes through :class:`OutputDir`:

1. :meth:`OutputDir.prepare`, before any computing, checks the target folder and creates a
   temporary folder beside it (``.NAME.cablers-XXXX``, creating missing parents): an impossible
   target fails at once. The target must not be a symbolic link, must be a folder if it exists,
   and may hold only files that cablers wrote (listed, with their SHA-256, in its manifest
   ``.cablers-manifest.json``), unless ``force``. The run or study file being read is never
   overwritten, ``force`` or not.
2. The files are written into the temporary folder (new files, never through a link).
3. :meth:`OutputDir.commit`, once everything succeeded, moves them into place: a new target is
   the temporary folder renamed; in an existing one each file is replaced by a rename (a link in
   its place is replaced, its target untouched), the files an earlier run of the same command
   wrote and this one did not are removed, and the manifest is rewritten. Ctrl-C during the
   moves is held back until they are done.
4. On any failure or Ctrl-C before the commit, :meth:`OutputDir.discard` removes the temporary
   folder (and the parents it created): the target is left as it was.

Each command has its own file names (:data:`COMMAND_FILES`), so commands writing into the same
folder never replace each other's files; ``paper`` and ``run`` write the same kind of files.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import os
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, TYPE_CHECKING, Any, Self

from cablers.files.input import os_reason as _reason
from cablers.files.input import read_input_file
from cablers.limits import MAX_RUN_FILE_BYTES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "COMMAND_FILES",
    "MANIFEST_NAME",
    "OutputDir",
    "OutputError",
    "read_input_file",
]

#: The manifest cablers keeps in each folder it writes: which files it wrote, for which command.
MANIFEST_NAME = ".cablers-manifest.json"
_MANIFEST_FORMAT = 1

_RUN_STEMS = ("fig2", "fig3", "fig4", "modal", "mc", "exceed")

#: The files each command may write. ``paper`` and ``run`` write the same kind of output; no
#: other two commands share a name.
COMMAND_FILES: dict[str, frozenset[str]] = {
    "run": frozenset(
        [f"{s}.{ext}" for s in _RUN_STEMS for ext in ("png", "svg", "csv")]
        + ["summary.json", "report.md", "params.toml"]
    ),
    "convergence": frozenset({"convergence.csv", "convergence.png"}),
    "parking": frozenset({"parking.csv", "parking.png"}),
    "sweep": frozenset({"sweep.csv", "sweep.png", "sweep.json"}),
    "optimize": frozenset({"optimize.json", "optimize_history.csv", "optimize.png"}),
    "exceedance": frozenset(
        {"exceedance.csv", "exceedance.json", "exceedance.png", "exceedance.md"}
    ),
}
_GROUP = {"paper": "run", "run": "run", "convergence": "convergence", "sweep": "sweep"}
_GROUP["optimize"] = "optimize"
_GROUP["parking"] = "parking"
_GROUP["exceedance"] = "exceedance"


class OutputError(ValueError):
    """The output folder cannot be used (it holds files cablers did not write, it is a link or a
    file, it cannot be created or written, or a file would replace the input). One line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


# --------------------------------------------------------------------------------------------
# the manifest
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Entry:
    command: str
    size: int
    sha256: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"command": self.command, "size": self.size, "sha256": list(self.sha256)}


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_manifest(folder: Path) -> dict[str, _Entry] | None:
    """The manifest of ``folder``; ``None`` if there is none or it is not one of ours."""
    path = folder / MANIFEST_NAME
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return {}
    if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_RUN_FILE_BYTES:
        return None
    try:
        data = json.loads(read_input_file(path, "manifest"))
        if data.get("cablers_manifest") != _MANIFEST_FORMAT:
            return None
        files: dict[str, _Entry] = {}
        for name, e in data["files"].items():
            if not (isinstance(name, str) and _plain_name(name)):
                return None
            sha = e["sha256"]
            if not (
                isinstance(e["command"], str)
                and isinstance(e["size"], int)
                and isinstance(sha, list)
                and all(isinstance(x, str) for x in sha)
            ):
                return None
            files[name] = _Entry(e["command"], e["size"], tuple(sha))
        return files
    except (ValueError, KeyError, TypeError, AttributeError):
        return None


def _plain_name(name: str) -> bool:
    return (
        bool(name)
        and name not in (".", "..")
        and "/" not in name
        and os.sep not in name
        and (os.altsep is None or os.altsep not in name)
        and "\0" not in name
    )


def _manifest_text(files: dict[str, _Entry]) -> str:
    from cablers import __version__

    data = {
        "cablers_manifest": _MANIFEST_FORMAT,
        "cablers_version": __version__,
        "note": "the files cablers wrote here; a later run replaces or removes only these",
        "files": {name: files[name].to_json() for name in sorted(files)},
    }
    return json.dumps(data, indent=2) + "\n"


# --------------------------------------------------------------------------------------------
# signals
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold back Ctrl-C (SIGINT) while the body runs, then deliver it. Only in the main thread
    (elsewhere Python runs no signal handlers anyway)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        pending.append(signum)

    try:
        previous = signal.signal(signal.SIGINT, hold)
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pending and callable(previous):
            previous(signal.SIGINT, None)
        elif pending and previous == signal.SIG_DFL:  # pragma: no cover
            raise KeyboardInterrupt


# --------------------------------------------------------------------------------------------
# the output folder
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Scan:
    exists: bool
    ours: dict[str, _Entry]  # files of the manifest that are unchanged
    foreign: tuple[str, ...]  # every other entry (the manifest itself excluded if valid)
    manifest_ok: bool


def _default_dir_mode() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o777 & ~mask


class OutputDir:
    """The output folder of one command; see the module docstring.

    Parameters
    ----------
    target : the folder.
    command : ``"paper"``, ``"run"``, ``"convergence"``, ``"parking"``, ``"sweep"`` or
        ``"optimize"``: the names
        it may write (:data:`COMMAND_FILES`) and the files of its earlier runs.
    force : write into a folder that holds files cablers did not write (they are kept, except
        those with the name of a file of this run, which are replaced).
    protect : files that must never be replaced (the run or study file read).
    label : how messages name the folder (the CLI: ``"--out"``).

    Use as a context manager (``prepare`` on entry, ``discard`` on an exception) and call
    :meth:`commit` when every file is written.
    """

    def __init__(
        self,
        target: str | os.PathLike[str],
        command: str,
        *,
        force: bool = False,
        protect: Iterable[str | os.PathLike[str]] = (),
        label: str = "out_dir",
    ) -> None:
        if command not in _GROUP:
            raise ValueError(f"unknown command {command!r}")
        self.target = Path(target)
        self.command = command
        self.group = _GROUP[command]
        self.force = bool(force)
        self.protect = tuple(Path(p) for p in protect)
        self.label = label
        self._staging: Path | None = None
        self._created: list[Path] = []
        self._written: dict[str, None] = {}
        self._committed = False

    # -- context manager ---------------------------------------------------------------------

    def __enter__(self) -> Self:
        self.prepare()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is not None or not self._committed:
            self.discard()

    # -- checks --------------------------------------------------------------------------------

    def _where(self) -> str:
        return f"{self.label} {self.target}"

    def _scan(self) -> _Scan:
        try:
            st = os.lstat(self.target)
        except FileNotFoundError:
            return _Scan(False, {}, (), True)
        except OSError as exc:
            raise OutputError(f"{self._where()}: {_reason(exc)}") from None
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(
                f"{self._where()} is a symbolic link; cablers does not write through links "
                "(give the folder it points to)"
            )
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{self._where()}: exists and is not a folder")
        manifest = _read_manifest(self.target)
        ours: dict[str, _Entry] = {}
        foreign: list[str] = []
        try:
            entries = sorted(os.scandir(self.target), key=lambda e: e.name)
        except OSError as exc:
            raise OutputError(f"{self._where()}: cannot list the folder: {_reason(exc)}") from None
        own = self._staging.name if self._staging is not None else None
        for entry in entries:
            if (entry.name == MANIFEST_NAME and manifest is not None) or entry.name == own:
                continue
            recorded = (manifest or {}).get(entry.name)
            if recorded is not None and self._unchanged(entry, recorded):
                ours[entry.name] = recorded
            else:
                foreign.append(entry.name)
        return _Scan(True, ours, tuple(foreign), manifest is not None)

    @staticmethod
    def _unchanged(entry: os.DirEntry[str], recorded: _Entry) -> bool:
        try:
            if not entry.is_file(follow_symlinks=False):
                return False
            if entry.stat(follow_symlinks=False).st_size != recorded.size:
                return False
            return _sha256_file(Path(entry.path)) in recorded.sha256
        except OSError:
            return False

    def _check_foreign(self, scan: _Scan) -> None:
        if scan.foreign and not self.force:
            shown = ", ".join(f"`{n}`" for n in scan.foreign[:3])
            more = f" and {len(scan.foreign) - 3} more" if len(scan.foreign) > 3 else ""
            force = "--force" if self.label == "--out" else "force=True"
            raise OutputError(
                f"{self._where()}: the folder holds files cablers did not write ({shown}{more}); "
                f"choose another folder, or pass {force} to write into it anyway"
            )

    def _check_protected(self) -> None:
        names = COMMAND_FILES[self.group] | {MANIFEST_NAME}
        for src in self.protect:
            for name in names:
                path = self.target / name
                try:
                    same = os.path.lexists(path) and os.path.samefile(path, src)
                except OSError:
                    same = False
                if same:
                    raise OutputError(
                        f"{self._where()}: writing `{name}` would replace the input file {src}; "
                        "choose another folder"
                    )

    # -- prepare -------------------------------------------------------------------------------

    def prepare(self) -> Self:
        """Check the target and create the temporary folder beside it (see the module
        docstring). Raises :class:`OutputError`. Does nothing the second time."""
        if self._staging is not None:
            return self
        scan = self._scan()
        self._check_foreign(scan)
        self._check_protected()
        if scan.exists and not os.access(self.target, os.W_OK | os.X_OK):
            raise OutputError(f"{self._where()}: the folder is not writable")
        absolute = Path(os.path.abspath(self.target))
        parent = absolute.parent
        self._make_parents(parent)
        try:
            self._staging = Path(
                tempfile.mkdtemp(prefix=f".{absolute.name or 'out'}.cablers-", dir=parent)
            )
        except OSError as exc:
            if scan.exists:  # a writable folder in a read-only one (e.g. --out .): stage inside
                try:
                    self._staging = Path(tempfile.mkdtemp(prefix=".cablers-", dir=self.target))
                    return self
                except OSError:
                    pass
            self._remove_created()
            raise OutputError(
                f"{self._where()}: cannot create a folder in {parent}: {_reason(exc)}"
            ) from None
        return self

    def _make_parents(self, parent: Path) -> None:
        missing: list[Path] = []
        p = parent
        while True:
            try:
                st = os.lstat(p)
            except FileNotFoundError:
                missing.append(p)
                if p.parent == p:
                    break
                p = p.parent
                continue
            except OSError as exc:
                raise OutputError(f"{self._where()}: {p}: {_reason(exc)}") from None
            if not stat.S_ISDIR(os.stat(p).st_mode if stat.S_ISLNK(st.st_mode) else st.st_mode):
                raise OutputError(f"{self._where()}: {p} is not a folder")
            break
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except FileExistsError:
                continue
            except OSError as exc:
                self._remove_created()
                raise OutputError(f"{self._where()}: cannot create {d}: {_reason(exc)}") from None
            self._created.append(d)

    def _remove_created(self) -> None:
        for d in reversed(self._created):
            with contextlib.suppress(OSError):
                os.rmdir(d)
        self._created = []

    # -- writing -------------------------------------------------------------------------------

    @property
    def names(self) -> list[str]:
        """The files written so far (in order)."""
        return list(self._written)

    def _path(self, name: str) -> Path:
        if self._staging is None:
            self.prepare()
        assert self._staging is not None
        if self._committed:
            raise RuntimeError("the files of this OutputDir were already committed")
        if not _plain_name(name) or name not in COMMAND_FILES[self.group]:
            raise ValueError(f"`{name}` is not a file of cablers {self.command}")
        self._written[name] = None
        return self._staging / name

    @contextlib.contextmanager
    def open(self, name: str, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
        """A new file ``name`` in the temporary folder (``mode`` "w" or "wb")."""
        if mode not in ("w", "wb"):
            raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
        path = self._path(name)
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
        if mode == "w":
            kwargs.setdefault("encoding", "utf-8")
        try:
            fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0), 0o666)
            with os.fdopen(fd, mode, **kwargs) as fh:
                yield fh
        except OSError as exc:  # a full disk, a file size limit, an I/O error
            raise OutputError(
                f"{self._where()}: cannot write `{name}`: {_reason(exc)}; nothing was changed"
            ) from exc

    def write_text(self, name: str, text: str) -> None:
        """Write ``text`` (UTF-8) as ``name``."""
        with self.open(name, "w") as fh:
            fh.write(text)

    def write_json(self, name: str, data: Any) -> None:
        """Write ``data`` as indented UTF-8 JSON with a final newline as ``name``."""
        self.write_text(name, json.dumps(data, indent=2, ensure_ascii=False) + "\n")

    def write_bytes(self, name: str, data: bytes) -> None:
        """Write ``data`` as ``name``."""
        with self.open(name, "wb") as fh:
            fh.write(data)

    def savefig(self, fig: Figure, name: str, **kwargs: Any) -> None:
        """``fig.savefig`` into ``name`` (the format from its suffix)."""
        fmt = name.rsplit(".", 1)[-1]
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, **kwargs)
        self.write_bytes(name, buf.getvalue())

    # -- commit / discard ----------------------------------------------------------------------

    def discard(self) -> None:
        """Remove the temporary folder (and the parents :meth:`prepare` created); the target is
        left as it was. Safe to call more than once."""
        if self._staging is not None and not self._committed:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
            self._remove_created()

    def commit(self) -> list[str]:
        """Move the written files into the target (see the module docstring); returns their
        names. Raises :class:`OutputError` (the target then holds its earlier files, or, if the
        moves themselves failed, some of the new ones, each complete)."""
        if self._committed:
            return self.names
        if self._staging is None:
            raise RuntimeError("nothing to commit: prepare() was not called")
        staging = self._staging
        try:
            new = {name: self._entry(staging / name) for name in self._written}
            with _sigint_held():
                self._move_into_place(staging, new)
        except OSError as exc:
            raise OutputError(f"{self._where()}: cannot write the files: {_reason(exc)}") from exc
        self._committed = True
        self._staging = None
        self._created = []
        return self.names

    def _entry(self, path: Path) -> _Entry:
        return _Entry(self.command, os.lstat(path).st_size, (_sha256_file(path),))

    def _move_into_place(self, staging: Path, new: dict[str, _Entry]) -> None:
        scan = self._scan()
        if not scan.exists:
            (staging / MANIFEST_NAME).write_text(_manifest_text(new), encoding="utf-8")
            os.chmod(staging, _default_dir_mode())
            try:
                os.rename(staging, self.target)
                return
            except OSError as exc:
                if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY, errno.EISDIR):
                    raise
                (staging / MANIFEST_NAME).unlink()
                scan = self._scan()  # the target appeared meanwhile: merge into it
        self._check_foreign(scan)
        self._check_protected()
        conflicts = [n for n in new if n in scan.foreign]
        if conflicts and not self.force:  # pragma: no cover - caught by _check_foreign
            raise OutputError(f"{self._where()}: `{conflicts[0]}` is not a file cablers wrote")
        stale = [
            n for n, e in scan.ours.items() if _GROUP.get(e.command) == self.group and n not in new
        ]
        # While the files move, the manifest accepts both the old and the new contents.
        interim = dict(scan.ours)
        for n, e in new.items():
            old = scan.ours.get(n)
            interim[n] = _Entry(e.command, e.size, e.sha256 + (old.sha256 if old else ()))
        self._write_manifest(staging, interim)
        for n in new:
            _move(staging / n, self.target / n)
        for n in stale:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.target / n)
        final = {n: e for n, e in scan.ours.items() if n not in stale} | new
        self._write_manifest(staging, final)
        shutil.rmtree(staging, ignore_errors=True)

    def _write_manifest(self, staging: Path, files: dict[str, _Entry]) -> None:
        tmp = staging / MANIFEST_NAME
        tmp.write_text(_manifest_text(files), encoding="utf-8")
        _move(tmp, self.target / MANIFEST_NAME)


def _move(src: Path, dst: Path) -> None:
    """Rename ``src`` onto ``dst`` (replacing a file or link there, never following it); across
    file systems, copy beside ``dst`` first and rename that."""
    try:
        os.replace(src, dst)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        part = dst.with_name(f".{dst.name}.cablers-part")
        shutil.copyfile(src, part, follow_symlinks=False)
        os.replace(part, dst)
        os.unlink(src)
