"""Atomic writers of config files: a temporary file and a rename, so a crash never leaves half a file. Does I/O."""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any

import yaml


def _umask() -> int:
    """The process umask (read by setting it and putting it back: the only portable way)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_yaml_atomic(path: str | Path, data: dict[str, Any], header: str = "", backup: bool = True) -> Path | None:
    """Write YAML through a temporary file and a rename, so a crash never leaves half a file
    (:func:`write_text_atomic`). Returns the path of the backup of the previous file (``NAME.bak``) when there was one.
    """
    text = header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)
    return write_text_atomic(path, text, backup)


def write_text_atomic(path: str | Path, text: str, backup: bool = True) -> Path | None:
    """Write ``text`` through a temporary file and a rename, so a crash never leaves half a file.

    The file keeps the mode of the one it replaces (a new one gets ``0o666`` less the umask, like any file the
    user creates; ``mkstemp`` alone would make every rewrite ``0o600``); so does the backup.
    Returns the path of the backup of the previous file (``NAME.bak``) when there was one.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    backup_path = None
    try:
        mode = stat.S_IMODE(target.stat().st_mode) if target.exists() else 0o666 & ~_umask()
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fchmod(handle.fileno(), mode)
            os.fsync(handle.fileno())
        if backup and target.exists():
            backup_path = target.with_name(target.name + ".bak")
            shutil.copyfile(target, backup_path)
            shutil.copymode(target, backup_path)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return backup_path
