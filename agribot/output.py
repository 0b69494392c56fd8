"""Atomic writing of run outputs: a file is either complete or absent, never half-written.

Every output goes through a temporary file with a unique, unpredictable name in the target
folder (created exclusively, never through an existing name or a symlink) and a rename; the
file gets ordinary permissions (0o666 less the umask, as ``open()`` gives). :func:`unwritable`
checks an output path before a run, creating nothing.
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: Flags of a new temporary file: exclusive (an existing name, a symlink included, fails), no symlink.
_CREATE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
_ATTEMPTS = 100


def _json_default(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _token() -> str:
    """The random part of a temporary name (a function, so a test can make it predictable)."""
    return secrets.token_hex(8)


def reserve_temp(path: Path) -> tuple[int, Path]:
    """Create a new, empty, uniquely named file beside ``path`` (``.NAME.<random>.tmp<suffix>``).

    Returns its open descriptor (write-only) and name. The name never existed before, so no
    other writer's temporary file and no symlink planted at a guessable name is followed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(_ATTEMPTS):
        tmp = path.with_name(f".{path.name}.{_token()}.tmp{path.suffix}")
        try:
            return os.open(tmp, _CREATE, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary name after {_ATTEMPTS} attempts")


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a unique temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = reserve_temp(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_figure(fig: Any, path: Path, dpi: int = 90) -> None:
    """Save a matplotlib figure as PNG at ``path`` through :func:`write_atomic` and close it:
    rendered in memory, so two runs into one folder never splice their pictures."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_atomic(Path(path), buf.getvalue())


def write_json(path: Path, obj: Any) -> None:
    write_atomic(Path(path), (json.dumps(obj, indent=2, default=_json_default) + "\n").encode())


def write_jsonl(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    text = "".join(json.dumps(r, default=_json_default, sort_keys=True) + "\n" for r in rows)
    write_atomic(Path(path), text.encode())


def _folder_problem(folder: Path) -> str | None:
    """Why files cannot be created in ``folder`` (made if missing), or None; creates nothing."""
    if folder.exists():
        if not folder.is_dir():
            return f"{folder} is not a folder"
        return None if os.access(folder, os.W_OK | os.X_OK) else f"{folder} is not writable"
    ancestor = next((p for p in folder.absolute().parents if p.exists()), None)
    if ancestor is None or not ancestor.is_dir():
        return f"{folder}: {ancestor} is not a folder"
    if not os.access(ancestor, os.W_OK | os.X_OK):
        return f"{folder}: cannot create it, {ancestor} is not writable"
    return None


def unwritable(path: Path | str, kind: str = "folder", files: Iterable[str] = ()) -> str | None:
    """Why ``path`` cannot take outputs, or None; creates nothing (checked before a run).

    ``kind`` "folder": an output folder, created if missing, into which ``files`` are written;
    "file": one output file, written beside its parent's other files.
    """
    path = Path(path)
    if kind == "file":
        if path.is_dir():
            return f"{path} is a folder, not a file"
        return _folder_problem(path.parent)
    problem = _folder_problem(path)
    if problem is None:
        clash = next((name for name in files if (path / name).is_dir()), None)
        if clash is not None:
            return f"{path / clash} is a folder, not a file"
    return problem
