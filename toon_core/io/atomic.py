"""Write files whole or not at all: to a temporary file beside the target, then rename.

The temporary file is hidden and names its writer:
``.<target name>.<host>.<pid>.<random>.partial<suffix>``.  An exception or a
signal that Python sees (Ctrl-C, SIGTERM turned into an exception) removes it;
a writer killed outright (SIGKILL, a crash) cannot, so later writers clean up:
:func:`atomic_path` removes the stale temporary files of its own target, and
:func:`remove_stale_partials` those of a whole folder.  A temporary file is
stale when its writer was on this host and is no longer running, or when it
has not changed for :data:`STALE_SECONDS` (a writer on another machine).
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import tempfile
import time
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import ToonError

STALE_SECONDS = 3600.0
_PARTIAL = re.compile(r"^\.(?P<name>.+)\.(?P<host>[^.]*)\.(?P<pid>\d+)\.[^.]+\.partial(?:\.[^.]*)?$")


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", socket.gethostname().split(".")[0]) or "host"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    On any exception (KeyboardInterrupt and SystemExit included) the temporary
    file is removed and the target is untouched.  ToonError when the folder is
    missing, is a file, or is not writable, or when the target is a folder.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        existing = folder
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if existing.exists() and not existing.is_dir():
            raise ToonError(f"cannot write {target}: {existing} is a file, not a folder")
        raise ToonError(f"cannot write {target}: the folder {folder} does not exist")
    if target.is_dir():
        raise ToonError(f"cannot write {target}: it is a folder")
    _remove_stale(folder, target.name)
    try:
        handle, temporary = tempfile.mkstemp(
            prefix=f".{target.name}.{_host()}.{os.getpid()}.", suffix=f".partial{target.suffix}", dir=folder
        )
    except OSError as error:
        raise ToonError(f"cannot write {target}: {error.strerror} (is the folder writable?)") from None
    os.close(handle)
    temporary = Path(temporary)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def is_partial(path: str | os.PathLike) -> bool:
    """True for a temporary file of :func:`atomic_path`."""
    return _PARTIAL.match(Path(path).name) is not None


def remove_stale_partials(folders: Iterable[str | os.PathLike]) -> list[Path]:
    """Remove the stale temporary files (see the module docstring) in ``folders``.

    Live writers' files are left alone.  Returns what was removed; never raises
    for files that vanish meanwhile or cannot be removed.
    """
    removed: list[Path] = []
    for folder in {Path(f) for f in folders}:
        removed += _remove_stale(folder, None)
    return removed


def _remove_stale(folder: Path, name: str | None) -> list[Path]:
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    host, now = _host(), time.time()
    for entry in entries:
        if not entry.name.startswith("."):
            continue
        match = _PARTIAL.match(entry.name)
        if match is None or (name is not None and match["name"] != name):
            continue
        try:
            age = now - entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        stale = age > STALE_SECONDS
        if match["host"] == host:
            stale = stale or not _running(int(match["pid"]))
        if stale:
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return _not_zombie(pid)


def _not_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            return handle.read().rsplit(b")", 1)[-1].split()[0] != b"Z"
    except OSError:
        return True


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
