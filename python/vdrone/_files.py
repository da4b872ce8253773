"""New files that never replace anything: the one way the Python side writes a file.

The rule is the simulator's for its logs (docs/RELIABILITY.md, rows 11 and 20):

* a target that exists in any form (a regular file, a symlink to anything or dangling, a FIFO, a
  socket, a device, a directory) is refused, and so is a path that cannot name a new file (empty,
  ending in a separator, a name longer than the file system allows, a parent that is not a
  directory): an :class:`~vdrone.InputError` naming the argument (a missing directory: a
  ``FileNotFoundError``, as the file system would say it), raised by :func:`check_new` /
  :meth:`NewFiles.check` *before* any work is done;
* the content goes to a temporary file ``.<name>.<random>.partial`` created exclusively
  (``O_CREAT | O_EXCL | O_NOFOLLOW``: nothing existing is opened or followed) in the target's
  directory, is flushed and fsynced, and is then linked to its name with ``link(2)``, which fails
  rather than replaces if anything has appeared there meanwhile (a planted symlink included);
  the temporary name is removed either way;
* :class:`NewFiles` stages several files and :meth:`NewFiles.commit` links them all or, if one
  cannot be linked, removes the ones it already linked (only while they are still its own file,
  by inode) and every temporary file: a report of several files is all written or none is.

A temporary name is the target's name cut to fit the file system's name limit (``NAME_MAX``), so
any legal target name can be written. On a file system without hard links (``EPERM`` /
``ENOTSUP``) the final name is created exclusively and the content copied into it: still never
a replacement, but a reader may see the file before it is complete.
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from ._vdrone import InputError

__all__ = ["NewFiles", "check_dir", "check_new", "write_new"]

_SUFFIX = ".partial"
# O_NOFOLLOW / O_CLOEXEC / O_BINARY where the platform has them
_FLAGS = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
          | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
_NO_LINK = {errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.ENOSYS, errno.EMLINK}


def _what(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a regular file is there; vdrone never replaces a file"
    if stat.S_ISLNK(mode):
        return "a symlink is there; vdrone never writes through or replaces one"
    if stat.S_ISDIR(mode):
        return "a directory is there"
    return "a special file (FIFO, socket or device) is there"


def _fspath(path: Any, argument: str) -> str:
    if not isinstance(path, str | os.PathLike):
        raise TypeError(f"`{argument}` must be a path, got {type(path).__name__}")
    p = os.fspath(path)
    if not isinstance(p, str):
        raise TypeError(f"`{argument}` must be a str path, got {type(p).__name__}")
    if p == "":
        raise InputError(f"`{argument}` = '': an empty path (expected a file path)")
    if "\0" in p:
        raise InputError(f"`{argument}` = {p!r}: a path with a NUL character")
    return p


def _name_max(directory: str) -> int:
    """``NAME_MAX`` (bytes) of the file system of ``directory`` (or of its nearest existing
    ancestor); 255 where it cannot be asked."""
    d = os.path.abspath(directory)
    while not os.path.isdir(d) and os.path.dirname(d) != d:
        d = os.path.dirname(d)
    try:
        return int(os.pathconf(d, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):  # pragma: no cover - platform dependent
        return 255


def check_dir(path: Any, argument: str) -> Path:
    """``path`` as a directory to write new files into: an existing directory (a symlink to one
    is followed: nothing is written through it), or a path to be created whose nearest existing
    ancestor is a directory. Else :class:`~vdrone.InputError` naming ``argument``."""
    p = _fspath(path, argument)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as e:
        raise InputError(f"`{argument}` = {p!r}: cannot be inspected ({e.strerror})") from None
    if mode is not None:
        if not stat.S_ISDIR(mode):
            raise InputError(f"`{argument}` = {p!r}: not a directory ({_what(mode)})")
        return Path(p)
    if os.path.lexists(p):
        raise InputError(f"`{argument}` = {p!r}: a dangling symlink is there (expected a "
                         "directory)")
    parent = os.path.dirname(os.path.abspath(p))
    while not os.path.lexists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise InputError(f"`{argument}` = {p!r}: cannot be created ({parent!r} is not a "
                         "directory)")
    for part in Path(p).parts:
        if len(os.fsencode(part)) > _name_max(parent):
            raise InputError(f"`{argument}` = {p!r}: the name {part[:40]!r}… is longer than the "
                             f"file system allows ({_name_max(parent)} bytes)")
    return Path(p)


def check_new(path: Any, argument: str, *, create_dirs: bool = False) -> Path:
    """``path`` as a new file to write: refuses (:class:`~vdrone.InputError` naming ``argument``
    and what is there) an empty path, one ending in a separator, an existing target of any kind,
    a name longer than the file system's limit; a directory that is missing or not a directory
    is a ``FileNotFoundError`` / ``NotADirectoryError`` naming ``argument`` (unless
    ``create_dirs``: then it must be creatable, see :func:`check_dir`)."""
    p = _fspath(path, argument)
    if p.endswith(("/", os.sep)) or os.path.basename(p) in ("", ".", ".."):
        raise InputError(f"`{argument}` = {p!r}: not a file path (it has no file name)")
    try:
        mode: int | None = os.lstat(p).st_mode
    except FileNotFoundError:
        mode = None
    except NotADirectoryError:
        raise InputError(f"`{argument}` = {p!r}: its directory is not a directory") from None
    except OSError as e:
        if e.errno == errno.ENAMETOOLONG:
            raise InputError(f"`{argument}` = {p!r}: a name is longer than the file system "
                             "allows") from None
        raise InputError(f"`{argument}` = {p!r}: cannot be inspected ({e.strerror})") from None
    if mode is not None:
        raise InputError(f"`{argument}` = {p!r}: expected a path where nothing exists yet "
                         f"({_what(mode)})")
    directory = os.path.dirname(p) or "."
    if create_dirs:
        check_dir(directory, argument)
    elif not os.path.isdir(directory):
        # as the file system would say it, but before any work: an OSError naming the argument
        if not os.path.lexists(directory):
            raise FileNotFoundError(errno.ENOENT, f"`{argument}` = {p!r}: its directory "
                                    f"{directory!r} does not exist", p)
        raise NotADirectoryError(errno.ENOTDIR, f"`{argument}` = {p!r}: its directory "
                                 f"{directory!r} is not a directory", p)
    limit = _name_max(directory)
    if len(os.fsencode(os.path.basename(p))) > limit:
        raise InputError(f"`{argument}` = {p!r}: the file name is longer than the file system "
                         f"allows ({limit} bytes)")
    return Path(p)


def _temp_name(name: str, limit: int) -> str:
    """``.<name>.<random>.partial``, with ``name`` cut so that the whole fits in ``limit`` bytes."""
    tail = f".{secrets.token_hex(6)}{_SUFFIX}"
    room = limit - 1 - len(tail)
    raw = os.fsencode(name)[:max(room, 1)]
    return "." + raw.decode(errors="ignore") + tail


def _fsync_dir(directory: str) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # pragma: no cover - platform dependent (no directory fds)
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some file systems refuse a directory fsync
        pass
    finally:
        os.close(fd)


class _Staged:
    """One staged file: its final path, its temporary path and the inode of the temporary."""

    def __init__(self, final: str, temp: str, ino: tuple[int, int], argument: str) -> None:
        self.final, self.temp, self.ino, self.argument = final, temp, ino, argument
        self.linked = False


class NewFiles:
    """Several new files written all or none (see the module doc).

    ``check`` every target first (before the work that produces them), then ``open`` /
    ``write_bytes`` / ``write_text`` each (content to an exclusive temporary file in the target's
    directory, parent directories created as needed), then ``commit``. A context manager: leaving
    it without a commit, or by an exception, removes every temporary file and every directory it
    created (if empty)."""

    def __init__(self) -> None:
        self._staged: list[_Staged] = []
        self._dirs: list[str] = []
        self._committed = False

    def __enter__(self) -> NewFiles:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._committed:
            self.discard()

    def check(self, path: Any, argument: str) -> Path:
        """:func:`check_new` with missing directories allowed (they are created on staging)."""
        p = check_new(path, argument, create_dirs=True)
        if any(os.path.abspath(s.final) == os.path.abspath(p) for s in self._staged):
            raise InputError(f"`{argument}` = {str(p)!r}: named twice in one report")
        return p

    def _mkdirs(self, directory: str) -> None:
        missing = []
        d = os.path.abspath(directory)
        while not os.path.lexists(d):
            missing.append(d)
            d = os.path.dirname(d)
        for d in reversed(missing):
            os.mkdir(d)
            self._dirs.append(d)

    @contextmanager
    def open(self, path: Any, argument: str = "path") -> Iterator[IO[bytes]]:
        """A binary file to write the content of the new file ``path`` into (its temporary
        file); staged when the block ends without an exception."""
        final = os.fspath(self.check(path, argument))
        directory = os.path.dirname(final) or "."
        self._mkdirs(directory)
        limit = _name_max(directory)
        while True:
            temp = os.path.join(directory, _temp_name(os.path.basename(final), limit))
            try:
                fd = os.open(temp, _FLAGS, 0o666)
                break
            except FileExistsError:  # pragma: no cover - 48 random bits
                continue
        try:
            with os.fdopen(fd, "wb") as f:
                yield f
                f.flush()
                os.fsync(f.fileno())
                st = os.fstat(f.fileno())
        except BaseException:
            os.unlink(temp)
            raise
        self._staged.append(_Staged(final, temp, (st.st_dev, st.st_ino), argument))

    def write_bytes(self, path: Any, data: bytes, argument: str = "path") -> Path:
        """Stage ``data`` as the new file ``path``."""
        with self.open(path, argument) as f:
            f.write(data)
        return Path(path)

    def write_text(self, path: Any, text: str, argument: str = "path") -> Path:
        """Stage ``text`` (UTF-8) as the new file ``path``."""
        return self.write_bytes(path, text.encode("utf-8"), argument)

    def write_with(self, path: Any, write: Callable[[IO[bytes]], object],
                   argument: str = "path") -> Path:
        """Stage the new file ``path`` written by ``write(file)``."""
        with self.open(path, argument) as f:
            write(f)
        return Path(path)

    def _link(self, s: _Staged) -> None:
        try:
            os.link(s.temp, s.final, follow_symlinks=False)
        except FileExistsError:
            raise FileExistsError(
                errno.EEXIST, f"`{s.argument}` = {s.final!r}: something appeared at the path "
                "while it was being written; it was left as it is and nothing was written",
                s.final) from None
        except OSError as e:
            if e.errno not in _NO_LINK:
                raise
            # no hard links here: create the name exclusively and copy (never a replacement)
            fd = os.open(s.final, _FLAGS, 0o666)
            with os.fdopen(fd, "wb") as dst, open(s.temp, "rb") as src:
                st = os.fstat(dst.fileno())
                s.ino = (st.st_dev, st.st_ino)
                while chunk := src.read(1 << 20):
                    dst.write(chunk)
                dst.flush()
                os.fsync(dst.fileno())
        s.linked = True

    def commit(self) -> list[Path]:
        """Link every staged file to its name; all or none (see the class doc). Returns the
        paths written."""
        try:
            for s in self._staged:
                self._link(s)
        except BaseException:
            self.discard()
            raise
        for s in self._staged:
            os.unlink(s.temp)
        for d in sorted({os.path.dirname(s.final) or "." for s in self._staged}):
            _fsync_dir(d)
        self._committed = True
        return [Path(s.final) for s in self._staged]

    def discard(self) -> None:
        """Remove every temporary file, every final name this object already linked (while it is
        still its file) and every directory it created (when empty)."""
        for s in self._staged:
            if s.linked:
                try:
                    st = os.lstat(s.final)
                    if (st.st_dev, st.st_ino) == s.ino:
                        os.unlink(s.final)
                except OSError:
                    pass
                s.linked = False
            try:
                os.unlink(s.temp)
            except FileNotFoundError:
                pass
        self._staged.clear()
        for d in reversed(self._dirs):
            try:
                os.rmdir(d)
            except OSError:
                pass
        self._dirs.clear()


def write_new(path: Any, data: bytes | str, argument: str = "path") -> Path:
    """Write ``data`` (``str`` as UTF-8) as the new file ``path`` (see the module doc): an
    :class:`~vdrone.InputError` naming ``argument`` if anything is at ``path`` or it cannot name
    a new file in an existing directory; ``FileExistsError`` if something appeared there while
    writing."""
    check_new(path, argument)
    with NewFiles() as files:
        if isinstance(data, str):
            files.write_text(path, data, argument)
        else:
            files.write_bytes(path, data, argument)
        return files.commit()[0]
