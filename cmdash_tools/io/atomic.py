"""Atomic writes: write to a temporary name beside the target, then rename into place."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import DataError


def check_output(path: str | Path, force: bool) -> Path:
    """Refuse to overwrite an existing output unless `force`."""
    path = Path(path)
    if path.exists() and not force:
        raise DataError(path, "already exists (use --force to overwrite)")
    # Fail before any work when the output cannot be created at all (so no other output is written first).
    p = path.parent
    while not p.exists() and p != p.parent:
        p = p.parent
    if p.exists() and not p.is_dir():
        raise DataError(path, "cannot write the output: a folder above it is a file")
    return path


def _umask() -> int:
    """The process's umask, read without changing it where the system says it (Linux), since setting
    it to read it back races with other threads creating files."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def _public_mode(is_dir: bool) -> int:
    """The mode an ordinary open()/mkdir() would give: 0666/0777 less the umask (0644/0755 under 022).
    mkstemp and mkdtemp make private 0600/0700 temporaries, which a teammate could not read."""
    return (0o777 if is_dir else 0o666) & ~_umask()


def _cannot_write(path: Path, e: OSError) -> DataError:
    """An output that cannot be created (parent is a file, no permission, disk full) as a one-line error."""
    return DataError(path, f"cannot write the output ({e.strerror or e})")


def _make_parent(path: Path) -> list[Path]:
    """Create the missing folders above `path`; returns those it created, outermost first."""
    created, p = [], path.parent
    while not p.exists() and p != p.parent:
        created.append(p)
        p = p.parent
    created.reverse()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise DataError(path, "cannot write the output: a folder above it is a file") from None
    except OSError as e:
        raise _cannot_write(path, e) from None
    return created


def _remove_created(created: list[Path]) -> None:
    """Undo `_make_parent` after a failed run (only folders that are still empty)."""
    for p in reversed(created):
        with contextlib.suppress(OSError):
            p.rmdir()


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write one file atomically (a temporary name beside it, then a rename)."""
    write_files({Path(path): data})


def write_files(files: dict) -> None:
    """Write several files that belong together ({path: bytes}): every one goes to a temporary name
    beside its target first, and only when all are written are they renamed into place, so a failure
    (a target that is a folder, a full disk) leaves every target as it was."""
    paths = [Path(p) for p in files]
    for path in paths:
        if path.is_dir():
            raise DataError(path, "is a folder, expected a file name for the output")
    created: list[Path] = []
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in zip(paths, files.values()):
            created += _make_parent(path)
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            except OSError as e:
                raise _cannot_write(path, e) from None
            temps.append((tmp, path))
            try:
                os.fchmod(fd, _public_mode(False))
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
            except OSError as e:
                raise _cannot_write(path, e) from None
        for tmp, path in temps:
            try:
                os.replace(tmp, path)
            except OSError as e:
                raise _cannot_write(path, e) from None
    except BaseException:
        for tmp, _ in temps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        _remove_created(created)
        raise


def write_text(path: str | Path, text: str) -> None:
    write_bytes(path, text.encode())


def write_json(path: str | Path, obj) -> None:
    """obj as `json.dumps(obj, indent=1)` + a newline, atomically (jsontext.py: the same bytes, by C code)."""
    from .jsontext import dumps

    write_bytes(path, dumps(obj))


def read_input(path: str | Path, expected: str, missing: str = "no such file") -> bytes:
    """An input file's bytes; no file there, or a folder in its place, is a one-line DataError
    (`missing`, or "is a folder, expected `expected`")."""
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise DataError(path, missing) from None
    except IsADirectoryError:
        raise DataError(path, f"is a folder, expected {expected}") from None


def read_input_text(path: str | Path, expected: str) -> str:
    """An input text file (UTF-8), with read_input's errors and "not a text file"."""
    try:
        return read_input(path, expected).decode("utf-8")
    except UnicodeDecodeError:
        raise DataError(Path(path), "not a text file") from None


def read_json(path: str | Path, expected_format: str | None = None) -> dict:
    """Read a JSON file; with `expected_format`, check its `format` string."""
    path = Path(path)
    nonfinite: list = []

    def number(text: str) -> float:
        v = float(text)
        if not math.isfinite(v):
            nonfinite.append(text)
        return v

    try:
        obj = json.loads(read_input_text(path, "a JSON file"), parse_float=number, parse_constant=number)
    except json.JSONDecodeError as e:
        raise DataError(path, f"not valid JSON ({e.msg} at line {e.lineno})") from None
    from .schema import find_nonfinite

    # Walking a large document costs as much as parsing it: the parser flags a non-finite number, and
    # only then is the document walked for the key to name.
    bad = find_nonfinite(obj) if nonfinite else None
    if bad is not None:
        # Python's json reads NaN, Infinity and 1e999 (as inf); none is JSON, and none is a usable value.
        raise DataError(path, f"{bad}: not a finite number")
    if expected_format is not None:
        if not isinstance(obj, dict):
            raise DataError(path, f"expected a JSON object with format {expected_format!r}")
        fmt = obj.get("format")
        if fmt != expected_format:
            raise DataError(path, f"unknown format {fmt!r}, expected {expected_format!r}")
    return obj


@contextlib.contextmanager
def atomic_dir(path: str | Path, force: bool = False):
    """Yield a temporary folder that replaces `path` when the block succeeds, and vanishes otherwise.

    `path` may exist already when `force` is given (it is replaced whole); the block may read the
    old contents while it runs, which is how `-o` can name the same bundle as `--tables`.
    """
    path = Path(path)
    check_output(path, force)
    created = _make_parent(path)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
        os.chmod(tmp, _public_mode(True))
    except OSError as e:
        _remove_created(created)
        raise _cannot_write(path, e) from None
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise
    old = None
    try:
        if path.exists():
            old = path.with_name(f".{path.name}.old.{os.getpid()}")
            os.replace(path, old)
        os.replace(tmp, path)
    except OSError as e:
        if old is not None and not path.exists():
            os.replace(old, path)
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise _cannot_write(path, e) from None
    if old is not None:
        if old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink()


@contextlib.contextmanager
def atomic_stream(path: str | Path, force: bool = False):
    """Yield a binary file open at a temporary name beside `path`, renamed into place when the block
    succeeds and removed otherwise (for outputs too big to hold in memory, e.g. a long run's log)."""
    path = check_output(path, force)
    if path.is_dir():
        raise DataError(path, "is a folder, expected a file name for the output")
    created = _make_parent(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        _remove_created(created)
        raise _cannot_write(path, e) from None
    try:
        with os.fdopen(fd, "w+b") as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _remove_created(created)
        raise
