"""Every command checks where it will write before any work, and says why it cannot in one line.

The inputs given are bad too (an aspect ratio below 1, files that do not exist), so a command that
did any work before checking its outputs would fail on them instead, with another message.
The tests run as root on CI, where permissions do not stop writes: the places that cannot be
written are a path under a regular file, and ``/proc/sys`` (no folder can be made there, as on a
read-only file system); a folder without write permission is tested only when not root.
"""

import errno
import os
from pathlib import Path

import pytest

from rodsim.cli_common import run_cli
from rodsim.errors import InputError
from rodsim.files import atomic_output, ensure_output_file, ensure_output_folder

PROC_SYS = Path("/proc/sys")


def _argv(command, out, tmp_path):
    """Arguments of ``command`` writing to ``out`` (a folder; file outputs go inside it)."""
    missing = tmp_path / "missing"
    return {
        "pile": ["pile", "--alpha", "0.5", "--out", str(out / "pile.csv")],
        "render": ["render", f"{missing}.csv", "--out", str(out / "photo.png")],
        "sweep": ["sweep", "--alpha", "0.5", "--out", str(out)],
        "analyze": ["analyze", f"{missing}.png", "--out", str(out)],
        "measure": ["measure", f"{missing}.csv", "--out", str(out)],
        "report": ["report", "--experiment", str(missing), "--out", str(out)],
    }[command]


PROGRAM = {"pile": "rodsim", "render": "rodsim", "sweep": "rodsim",
           "analyze": "rodvision", "measure": "rodvision", "report": "rodvision"}


def _run(command, out, tmp_path, capsys):
    """Run the command; return its exit code and its stderr's lines."""
    program = PROGRAM[command]
    code = run_cli(program, "test", f"{program}.commands", _argv(command, out, tmp_path))
    return code, capsys.readouterr().err.strip().splitlines()


def _unwritable(kind, tmp_path):
    """A folder that cannot be made or written in, of the given kind."""
    if kind == "under_a_file":
        (tmp_path / "a_file").write_text("not a folder\n")
        return tmp_path / "a_file" / "out"
    if kind == "is_a_file":
        (tmp_path / "out").write_text("not a folder\n")
        return tmp_path / "out"
    if kind == "proc_sys":
        if not PROC_SYS.is_dir():
            pytest.skip("no /proc/sys on this system")
        return PROC_SYS / "rodpiles-test" / "out"
    if kind == "no_permission":
        if os.geteuid() == 0:
            pytest.skip("root writes whatever the permissions")
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        return locked / "out"
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["under_a_file", "is_a_file", "proc_sys", "no_permission"])
@pytest.mark.parametrize("command", list(PROGRAM))
def test_command_stops_before_work_with_one_line_naming_the_output(command, kind, tmp_path, capsys):
    out = _unwritable(kind, tmp_path)
    code, lines = _run(command, out, tmp_path, capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{PROGRAM[command]}: error: ")
    assert str(out) in lines[0]
    assert "missing" not in lines[0] and "alpha" not in lines[0]  # failed on the output, not the input


@pytest.mark.parametrize("command", ["pile", "render"])
def test_file_output_that_is_a_folder_is_refused(command, tmp_path, capsys):
    (tmp_path / "out" / "pile.csv").mkdir(parents=True)
    (tmp_path / "out" / "photo.png").mkdir()
    code, lines = _run(command, tmp_path / "out", tmp_path, capsys)
    assert code == 2 and len(lines) == 1
    assert "is an existing folder" in lines[0] and str(tmp_path / "out") in lines[0]


def test_ensure_output_folder_makes_the_folder_and_leaves_nothing_in_it(tmp_path):
    folder = ensure_output_folder(tmp_path / "a" / "b")
    assert folder.is_dir() and list(folder.iterdir()) == []
    assert ensure_output_file(tmp_path / "c" / "pile.csv") == tmp_path / "c" / "pile.csv"
    assert list((tmp_path / "c").iterdir()) == []


def test_atomic_output_names_the_file_when_the_folder_cannot_be_made(tmp_path):
    (tmp_path / "a_file").write_text("")
    target = tmp_path / "a_file" / "x.csv"
    with pytest.raises(InputError, match=f"^{target}: cannot write the file: {tmp_path / 'a_file'} is a file"):
        with atomic_output(target):
            pass


def test_atomic_output_turns_a_write_error_into_one_line_and_leaves_no_file(tmp_path):
    target = tmp_path / "x.csv"
    with pytest.raises(InputError, match=f"^{target}: cannot write the file \\(No space left on device\\)$"):
        with atomic_output(target) as tmp:
            tmp.write_text("partial")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", list(PROGRAM))
def test_every_command_has_the_one_progress_switch(command, capsys):
    program = PROGRAM[command]
    with pytest.raises(SystemExit) as exit_info:
        run_cli(program, "test", f"{program}.commands", [command, "--help"])
    assert exit_info.value.code == 0
    help_text = capsys.readouterr().out
    assert "--no-progress" in help_text and "--quiet" not in help_text


@pytest.mark.parametrize("label, error, reason", [
    ("photos/a.png", "InputError: photos/a.png: no rods found in the photo", "photos/a.png: no rods found in the photo"),
    ("sweep/alpha_0020/pile_00", "InputError: alpha: must be at least 1", "sweep/alpha_0020/pile_00: alpha: must be at least 1"),
    ("sweep/alpha_0020/pile_00", "NotADirectoryError: [Errno 20] Not a directory",
     "sweep/alpha_0020/pile_00: NotADirectoryError: [Errno 20] Not a directory"),
])
def test_a_failed_item_is_named_once_then_what_went_wrong(label, error, reason):
    from rodsim.tasks import failure_reason

    assert failure_reason(label, error) == reason
