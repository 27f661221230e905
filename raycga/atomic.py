"""Atomic file output and clean interruption (standard library only, for every layer).

Every file raycga writes goes to a temporary file in the same folder and is
renamed into place only when complete, so that a reader never sees a partial
or corrupt file and a failure leaves nothing behind:

- :func:`atomic_write` writes one file;
- :class:`OutputSet` writes the files of one result (a render's EXR, PNG and
  camera model) all or nothing: they are staged in a hidden folder beside
  them and renamed into place together, under an exclusive lock of their
  folder (:func:`locked`), so that two writers of the same paths never leave
  a mixed set and a reader that takes the shared lock
  (:func:`locked`\\ ``(..., shared=True)``) always finds one complete set;
- :func:`check_output_file` and :func:`check_output_dir` check an output path
  before the work that produces it (:class:`~raycga.errors.OutputError`);
- :func:`signals_as_interrupts` turns SIGINT and SIGTERM into
  :class:`~raycga.errors.Interrupted`, so that every clean-up runs; a signal
  that comes while a set is being renamed into place (:func:`signals_deferred`)
  waits until the set is complete, and is raised at the next
  :func:`checkpoint`.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import select
import shutil
import signal
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterable

from .errors import Interrupted, OutputError

__all__ = ["atomic_write", "write_text", "OutputSet", "locked", "check_output_file",
           "check_output_dir", "signals_as_interrupts", "signals_deferred", "checkpoint",
           "temporary_folder", "GRACE_SECONDS"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_late: list[BaseException] = []        # signals that came while a set was committed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# -- signals -------------------------------------------------------------------------------

def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


#: Seconds the main thread has, after a SIGINT or SIGTERM, to unwind by itself
#: before the watchdog of :func:`signals_as_interrupts` ends the process.
GRACE_SECONDS = 10.0

_temporaries: set[str] = set()         # staging folders alive now (removed by a forced exit)


_forcing = threading.Event()            # set by a forced exit: no new temporaries


def _register(path) -> None:
    _temporaries.add(str(path))
    if _forcing.is_set():                   # the process is ending: the main thread raced it
        shutil.rmtree(path, ignore_errors=True)


def _unregister(path) -> None:
    _temporaries.discard(str(path))


def _force_exit(label: str, signum: int) -> None:
    """The main thread did not unwind (stuck in native code): remove the
    temporaries and end the process with ``128 + signum``."""
    _forcing.set()
    for _ in range(2):                      # again, for one the main thread made meanwhile
        for t in list(_temporaries):
            shutil.rmtree(t, ignore_errors=True)
        time.sleep(0.05)
    try:
        os.write(2, f"\n{label}: interrupted\n".encode())
    finally:
        os._exit(128 + signum)


def _watchdog(rfd: int, label: str) -> None:
    """Read the signal numbers Python's C-level handler writes to the wakeup
    fd (this thread runs while the main thread waits in native code with the
    GIL released); end the process on a second signal, or when the first one
    has not been acted on within :data:`GRACE_SECONDS`."""
    first = None
    while True:
        timeout = None if first is None else max(0.0, first[1] + GRACE_SECONDS - time.time())
        ready, _, _ = select.select([rfd], [], [], timeout)
        if not ready:                       # the grace period is over
            _force_exit(label, first[0])
        data = os.read(rfd, 64)
        if not data:                        # closed: the command is over
            return
        for signum in data:
            if signum not in _SIGNALS:
                continue
            if first is not None:
                _force_exit(label, first[0])
            first = (signum, time.time())


@contextlib.contextmanager
def signals_as_interrupts(label: str = "raycga"):
    """While active (main thread only), SIGINT and SIGTERM raise
    :class:`~raycga.errors.Interrupted` instead of ``KeyboardInterrupt`` or
    ending the process at once: temporary files are removed as the exception
    unwinds.  The command line runs every command under it.

    Python acts on a signal only when the main thread runs Python code; if it
    waits in native code (a render, a file write) for longer than
    :data:`GRACE_SECONDS` after the signal, or a second signal comes, a
    watchdog thread removes the staging folders, prints ``label:
    interrupted`` and ends the process with ``128 + signum``.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _raise_interrupted) for s in _SIGNALS}
    rfd, wfd = os.pipe()
    os.set_blocking(wfd, False)
    old_wakeup = signal.set_wakeup_fd(wfd, warn_on_full_buffer=False)
    dog = threading.Thread(target=_watchdog, args=(rfd, label), daemon=True,
                           name="raycga-signal-watchdog")
    dog.start()
    try:
        yield
    finally:
        signal.set_wakeup_fd(old_wakeup)
        for s, h in old.items():
            signal.signal(s, h)
        os.close(wfd)                       # the watchdog reads EOF and ends
        dog.join(timeout=1.0)
        os.close(rfd)
        _late.clear()


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM back while the block runs (a set being renamed
    into place must not stop half-way).

    In the main thread, the signals' handlers are swapped for one that only
    notes them (a signal may be delivered to any thread, but Python runs its
    handler in the main thread).  At the end the original handlers are put
    back and each noted signal is acted on: under :func:`signals_as_interrupts`
    its :class:`~raycga.errors.Interrupted` is kept for the next
    :func:`checkpoint` (the work the block protected is complete); otherwise
    the signal is raised again for its own handler (``KeyboardInterrupt``, or
    the end of the process for SIGTERM).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in _SIGNALS}
    if any(getattr(h, "_raycga_hold", False) for h in old.values()):
        yield                          # already held by an enclosing block
        return
    noted: list[int] = []

    def hold(signum, frame):
        noted.append(signum)
    hold._raycga_hold = True
    for s in _SIGNALS:
        signal.signal(s, hold)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for signum in dict.fromkeys(noted):
            if old[signum] is _raise_interrupted:
                _late.append(Interrupted(signum))
            else:
                signal.raise_signal(signum)


def checkpoint() -> None:
    """Raise the interruption that came while a set was committed, if any."""
    if _late:
        raise _late.pop(0)


# -- output paths --------------------------------------------------------------------------

def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def _check_folder(folder: Path, what: str, target: Path) -> None:
    """``folder`` (or the nearest folder above it that exists) can hold new files."""
    anc = _existing_ancestor(folder)
    if not anc.is_dir():
        raise OutputError(f"{what} '{target}': '{anc}' is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".raycga-probe.", dir=anc)
    except OSError as e:
        reason = e.strerror or str(e)
        raise OutputError(f"{what} '{target}': cannot write in the folder '{anc}' "
                          f"({reason})") from e
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str | os.PathLike, what: str = "output",
                      suffixes: Iterable[str] | None = None) -> Path:
    """Check, before the work, that ``path`` can be written as a file.

    Raises :class:`~raycga.errors.OutputError` (one line naming the path) when
    ``path`` is an existing folder, its suffix is not one of ``suffixes``, or
    its folder (or the nearest existing folder above it, where the missing
    ones would be made) is a file or is not writable.  Returns ``Path(path)``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> check_output_file(d / "a" / "out.exr", suffixes=[".exr"]).name
    'out.exr'
    >>> check_output_file(d, "output")
    Traceback (most recent call last):
    ...
    raycga.errors.OutputError: output '...' is a folder, not a file
    """
    path = Path(path)
    if suffixes is not None:
        suffixes = [s.lower() for s in suffixes]
        if path.suffix.lower() not in suffixes:
            raise OutputError(f"{what} '{path}' must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise OutputError(f"{what} '{path}' is a folder, not a file")
    _check_folder(path.parent, what, path)
    return path


def check_output_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Check, before the work, that ``path`` is (or can be made) a writable
    folder; :class:`~raycga.errors.OutputError` otherwise (an existing file,
    a folder that cannot be written).  Returns ``Path(path)``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} '{path}' is a file, not a folder")
    _check_folder(path, what, path)
    return path


# -- writing -------------------------------------------------------------------------------

@contextlib.contextmanager
def locked(folder: str | os.PathLike, shared: bool = False):
    """Hold an advisory lock (``flock``) of ``folder``: exclusive for a writer
    renaming a set into place, ``shared`` for a reader that wants one complete
    set (no file is created for it)."""
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)          # releases the lock


def atomic_write(path: str | os.PathLike, write: Callable[[str], object]) -> Path:
    """Write ``path`` through ``write(tmp)``, ``tmp`` a temporary file beside
    it that is renamed into place only on success: never a partial file.

    The file gets the permissions a plain ``open`` would give it (``0o666``
    less the umask).  Returns ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = atomic_write(d / "a.txt", lambda tmp: pathlib.Path(tmp).write_text("hi"))
    >>> (d / "a.txt").read_text(), sorted(p.name for p in d.iterdir())
    ('hi', ['a.txt'])
    """
    with OutputSet() as out:
        out.add(path, write)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


class OutputSet:
    """Files written all or nothing.

    :meth:`add` writes each file to a hidden staging folder beside its final
    path (``.<stem>.XXXXXXXX/``, one per output folder); :meth:`commit` (on a
    clean exit from the ``with`` block) renames them all into place under the
    folder's exclusive :func:`locked`, with SIGINT and SIGTERM held back
    (:func:`signals_deferred`).  On any error or interruption the staging
    folders are removed and nothing is left at the output paths.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with OutputSet() as out:
    ...     _ = out.add(d / "a.txt", lambda tmp: pathlib.Path(tmp).write_text("a"))
    ...     _ = out.add(d / "b.txt", lambda tmp: pathlib.Path(tmp).write_text("b"))
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    >>> try:
    ...     with OutputSet() as out:
    ...         _ = out.add(d / "c.txt", lambda tmp: pathlib.Path(tmp).write_text("c"))
    ...         raise RuntimeError("the second file fails")
    ... except RuntimeError:
    ...     pass
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    """

    def __init__(self):
        self._staging: dict[Path, Path] = {}        # output folder -> staging folder
        self._files: list[tuple[Path, Path]] = []   # (staged file, final path)
        self.committed = False

    def __enter__(self) -> "OutputSet":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
        return False

    @property
    def paths(self) -> list[Path]:
        """The final paths of the files added so far."""
        return [final for _, final in self._files]

    def staged(self, path: str | os.PathLike) -> Path:
        """A fresh staging path for the output ``path`` (write it, then
        :meth:`add` it with ``write=None``)."""
        path = Path(path)
        folder = path.parent
        if folder not in self._staging:
            folder.mkdir(parents=True, exist_ok=True)
            self._staging[folder] = Path(tempfile.mkdtemp(prefix=f".{path.stem}.", dir=folder))
            _register(self._staging[folder])
        return self._staging[folder] / path.name

    def add(self, path: str | os.PathLike, write: Callable[[str], object] | None) -> Path:
        """Stage the file ``path``, written by ``write(tmp)`` (``tmp`` a path
        in the staging folder with ``path``'s name; ``None``: already written
        at :meth:`staged`).  Returns ``path``."""
        checkpoint()
        path = Path(path)
        if any(final == path for _, final in self._files):
            raise ValueError(f"output '{path}' added twice to one set")
        tmp = self.staged(path)
        try:
            if write is not None:
                write(str(tmp))
            if not tmp.is_file():
                raise RuntimeError(f"writing '{path}' made no file")
            os.chmod(tmp, 0o666 & ~_umask())
        except BaseException:
            self.discard()
            raise
        self._files.append((tmp, path))
        return path

    def add_many(self, writes: dict) -> list[Path]:
        """Stage several files at once, written concurrently: ``writes`` maps
        each output path to its ``write(tmp)`` (as :meth:`add`), each run in a
        thread of its own (writers that release the GIL, as Mitsuba's
        ``Bitmap.write`` does, then share the cores).  The first error is
        raised once every writer has returned, and the set is discarded.
        Returns the paths.

        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with OutputSet() as out:
        ...     _ = out.add_many({d / f"{k}.txt": (lambda tmp, k=k: pathlib.Path(tmp).write_text(k))
        ...                       for k in "abc"})
        >>> sorted(p.read_text() for p in d.iterdir())
        ['a', 'b', 'c']
        """
        checkpoint()
        items = [(Path(p), w) for p, w in writes.items()]
        tmps = [self.staged(p) for p, _ in items]
        pool = ThreadPoolExecutor(max_workers=max(1, len(items)), thread_name_prefix="raycga-write")
        try:
            futures = [pool.submit(w, str(t)) for (_, w), t in zip(items, tmps)]
            for f in futures:
                f.result()
        except BaseException:          # an error, or an interruption while waiting:
            try:                       # the writers end before their folder goes
                pool.shutdown(wait=True, cancel_futures=True)
            finally:
                self.discard()
            raise
        pool.shutdown(wait=True)
        return [self.add(p, None) for p, _ in items]

    def commit(self) -> list[Path]:
        """Rename every staged file into place, all under the locks of their
        folders and with signals held back; returns the final paths."""
        if self.committed:
            return self.paths
        checkpoint()
        try:
            with signals_deferred(), contextlib.ExitStack() as stack:
                for folder in sorted(self._staging):
                    stack.enter_context(locked(folder))
                self._replace_all()
                self.committed = True
        finally:
            self.discard()
        return self.paths

    def _replace_all(self) -> None:
        """Rename the staged files into place; the files they replace are
        moved aside first and put back if any rename fails (all or nothing)."""
        for _, final in self._files:
            if final.is_dir():
                raise OutputError(f"output '{final}' is a folder, not a file")
        done: list[tuple[Path, Path | None]] = []
        try:
            for tmp, final in self._files:
                old = None
                if final.exists() or final.is_symlink():
                    old = tmp.with_name(f".old.{tmp.name}")
                    os.replace(final, old)
                done.append((final, old))
                os.replace(tmp, final)
        except BaseException:
            for final, old in reversed(done):
                with contextlib.suppress(OSError):
                    if old is not None:
                        os.replace(old, final)
                    else:
                        os.unlink(final)
            raise

    def discard(self) -> None:
        """Remove the staging folders (and what is left in them)."""
        for folder in self._staging.values():
            shutil.rmtree(folder, ignore_errors=True)
            _unregister(folder)
        self._staging.clear()


@contextlib.contextmanager
def temporary_folder(beside: str | os.PathLike):
    """A hidden temporary folder ``.<name>.XXXXXXXX`` beside ``beside`` (same
    file system, so its contents can be renamed into place), removed at the
    end, on an error, on an interruption and by a forced exit."""
    beside = Path(beside)
    beside.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{beside.name}.", dir=beside.parent))
    _register(tmp)
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        _unregister(tmp)
