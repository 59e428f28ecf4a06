"""Writing output files so that a failure never leaves a partial file that looks complete.

Every command checks where it will write before it does any work (:func:`ensure_output_folder`,
:func:`ensure_output_file`), and every file is written through :func:`atomic_output`; both turn
an :class:`OSError` into an :class:`~rodsim.errors.InputError` that names the path.
"""

import hashlib
import json
import os
import secrets
from contextlib import contextmanager
from pathlib import Path

from rodsim.errors import InputError


def ensure_output_folder(folder):
    """Make an output folder (and its parents) if needed and check that files can be created in it.

    Parameters
    ----------
    folder : str or Path

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    InputError
        The folder is an existing file, a folder on its path is a file, or it cannot be made or
        written in (no permission, a read-only file system); the message names the folder.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: the output folder is an existing file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _new_file_beside(folder / "write-check").unlink()
    except OSError as exc:
        raise InputError(_cannot_write(folder, exc, "cannot make or write in the output folder")) from None
    return folder


def ensure_output_file(path):
    """Check that an output file can be written: it is not a folder, and its folder is writable.

    Its folder is made if needed (:func:`ensure_output_folder`).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        As for :func:`ensure_output_folder`, or ``path`` is an existing folder.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: the output file is an existing folder")
    ensure_output_folder(path.parent)
    return path


def _cannot_write(path, exc, what="cannot write the file"):
    """One line naming ``path`` for an :class:`OSError` met while writing it."""
    blocker = next((parent for parent in Path(path).parents if parent.exists()), None)
    if blocker is not None and not blocker.is_dir():
        return f"{path}: {what}: {blocker} is a file, not a folder"
    return f"{path}: {what} ({exc.strerror or str(exc).removeprefix(f'{path}: ')})"


@contextmanager
def atomic_output(path):
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds.

    The temporary name keeps the suffix of ``path`` so that writers which pick the format from the
    extension (``cv2.imwrite``, ``DataFrame.to_csv`` with compression) behave as for ``path``.

    Parameters
    ----------
    path : str or Path
        The final output file. Its folder is created if needed.

    Raises
    ------
    InputError
        The folder cannot be made or the file cannot be written (any :class:`OSError`, in the
        block too); the message names ``path``.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = _new_file_beside(path)
    except OSError as exc:
        raise InputError(_cannot_write(path, exc)) from None
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(_cannot_write(path, exc)) from None
    finally:
        tmp.unlink(missing_ok=True)


def _new_file_beside(path):
    """Create an empty, uniquely named file beside ``path`` with the mode a new ``path`` would get.

    Unlike :func:`tempfile.mkstemp` (mode 0600) the file is opened with mode 0666, so the OS applies
    the process umask, as for any output file, without reading the umask (which is not thread-safe).
    """
    while True:
        candidate = path.with_name(f".{path.stem}.{secrets.token_hex(4)}{path.suffix}")
        try:
            os.close(os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return candidate


def _to_json_default(value):
    """Turn numpy scalars and arrays, and paths, into plain JSON values."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def write_json(path, data):
    """Write ``data`` as indented JSON, atomically (numpy values are converted)."""
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=_to_json_default) + "\n")


def file_sha256(path):
    """The SHA-256 digest (hex) of a file's bytes: the file's identity wherever it lies."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_json(path):
    """Read a JSON file, raising :class:`~rodsim.errors.InputError` naming the file on failure."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not readable as JSON ({exc})") from None
