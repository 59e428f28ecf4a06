"""Writing output files so that a failure never leaves a partial file that looks complete."""

import json
import os
import secrets
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_output(path):
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds.

    The temporary name keeps the suffix of ``path`` so that writers which pick the format from the
    extension (``cv2.imwrite``, ``DataFrame.to_csv`` with compression) behave as for ``path``.

    Parameters
    ----------
    path : str or Path
        The final output file. Its folder is created if needed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _new_file_beside(path)
    try:
        yield tmp
        os.replace(tmp, path)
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


def read_json(path):
    """Read a JSON file, raising :class:`~rodsim.errors.InputError` naming the file on failure."""
    from rodsim.errors import InputError

    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not readable as JSON ({exc})") from None
