"""Write files whole or not at all: to a temporary file beside the target, then rename.

The temporary file is hidden and names its writer:
``.<target name>.<host>.<pid>.<random>.partial<suffix>`` (a name too long for the file
system cut and hashed, see :func:`_tag`).  An exception or a
signal that Python sees (Ctrl-C, SIGTERM turned into an exception) removes it;
a writer killed outright (SIGKILL, a crash) cannot, so later writers clean up:
:func:`atomic_path` removes the stale temporary files of its own target, and
:func:`remove_stale_partials` those of a whole folder.  A temporary file is
stale when its writer was on this host and is no longer running, or when it
has not changed for :data:`STALE_SECONDS` (a writer on another machine).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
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
    missing, is a file, or is not writable, when the target is a folder or its
    name is longer than the file system allows, and when writing fails (disk
    full, file size limit): the message names ``path``, not the temporary file.
    A temporary name that would be too long holds a shortened name and a hash.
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
    limit = _name_max(folder)
    size = len(os.fsencode(target.name))
    if size > limit:
        raise ToonError(f"cannot write {target}: its file name is {size} bytes long, over the file system's "
                        f"limit of {limit}: choose a shorter name")
    suffix = f".partial{target.suffix}" if len(os.fsencode(target.suffix)) <= 16 else ".partial"
    tag = _tag(target.name, limit - len(os.fsencode(f".{_host()}.{os.getpid()}.{'x' * 8}{suffix}")) - 1)
    _remove_stale(folder, tag)
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{tag}.{_host()}.{os.getpid()}.", suffix=suffix, dir=folder)
    except OSError as error:
        hint = " (is the folder writable?)" if error.errno in (errno.EACCES, errno.EPERM, errno.EROFS) else ""
        raise ToonError(f"cannot write {target}: {error.strerror or error}{hint}") from None
    os.close(handle)
    temporary = Path(temporary)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, target)
    except BaseException as error:
        with contextlib.suppress(OSError):
            temporary.unlink()
        reason = _write_failure(error, temporary)
        if reason is not None:  # the disk is full, a size limit...: say which output, not the temporary name
            raise ToonError(f"cannot write {target}: {reason}") from None
        raise


_HINTS = {errno.EFBIG: " (over the file size limit: ulimit -f?)", errno.ENOSPC: " (the disk is full)",
          errno.EDQUOT: " (over the disk quota)"}


def _write_failure(error: BaseException, temporary: Path) -> str | None:
    """Why writing failed, for an OSError or an OpenEXR error about the temporary file; else None."""
    if isinstance(error, OSError) and error.strerror and error.filename in (None, str(temporary), temporary):
        return f"{error.strerror}{_HINTS.get(error.errno, '')}"
    if isinstance(error, RuntimeError) and str(temporary) in str(error):  # OpenEXR: 'Failed to write ... "<path>". <why>.'
        text = " ".join(str(error).split())
        why = text.split(str(temporary), 1)[1].strip(' ".').rstrip(".")
        code = next((code for code, name in ((errno.ENOSPC, "No space left"), (errno.EFBIG, "File too large"),
                                             (errno.EDQUOT, "quota")) if name in why), None)
        return (why or "OpenEXR could not write it") + _HINTS.get(code, "")
    return None


def name_too_long(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be a file name here (a part longer than the file system allows), or None."""
    path = Path(path)
    folder = path.parent
    while folder != folder.parent and not os.path.isdir(folder):  # isdir: False for a name too long
        folder = folder.parent
    limit = _name_max(folder)
    for part in path.parts:
        size = len(os.fsencode(part))
        if size > limit:
            shown = part if len(part) <= 40 else f"{part[:20]}...{part[-12:]}"
            return (f"{path}: the name {shown!r} is {size} bytes long, over the file system's limit of {limit}; "
                    "choose a shorter name")
    return None


def _name_max(folder: Path) -> int:
    """The longest file name (bytes) the folder's file system takes (255 where it cannot be asked)."""
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def _tag(name: str, room: int) -> str:
    """``name`` as the temporary file's name holds it: whole if it fits in ``room`` bytes, else cut
    and made unique again by a hash (``<start of the name>~<8 hex digits>``)."""
    encoded = os.fsencode(name)
    if len(encoded) <= room:
        return name
    digest = hashlib.sha1(encoded).hexdigest()[:8]
    head = encoded[:max(1, room - 9)].decode("utf-8", "ignore") or "x"
    return f"{head}~{digest}"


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
