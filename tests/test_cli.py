"""The command line: a CSV round trip at full precision and one-line errors."""

import csv
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_lib import paper_scenario
from twolink_lib.cli import CSV_COLUMNS, main


def run(*arguments, cwd):
    return subprocess.run([sys.executable, "-m", "twolink_lib", *arguments], cwd=cwd,
                          capture_output=True, text=True)


@pytest.mark.slow
def test_csv_round_trip_is_exact(tmp_path, paper_result):
    completed = run("simulate", "--scenario", "paper", "--csv", "out.csv", "--plot", "out.png", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert "RMS 2.76 mm, max 4.70 mm" in completed.stdout
    with open(tmp_path / "out.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (1001, 13)
    expected = np.column_stack([paper_result.t, paper_result.q, paper_result.dq, paper_result.q_des,
                                paper_result.tau, paper_result.xe, paper_result.ye,
                                paper_result.xe_d, paper_result.ye_d])
    assert np.array_equal(data, expected)  # bit for bit: full double precision
    assert (tmp_path / "out.png").stat().st_size > 10_000


def test_reference_engine_from_the_command_line(tmp_path):
    assert main(["simulate", "--csv", str(tmp_path / "r.csv"), "--engine", "reference"]) == 0


@pytest.mark.parametrize("arguments, message", [
    (["simulate", "--scenario", "moon", "--csv", "x.csv"], "invalid choice: 'moon'"),
    (["simulate", "--engine", "ode45", "--csv", "x.csv"], "invalid choice: 'ode45'"),
    (["simulate"], "required: --csv"),
    (["simulate", "--csv", "no/such/folder/x.csv"], "does not exist"),
    (["simulate", "--csv", "x.csv", "--colour"], "unrecognized arguments: --colour"),
    ([], "required: command"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, arguments, message):
    completed = run(*arguments, cwd=tmp_path)
    assert completed.returncode == 2
    assert message in completed.stderr
    assert completed.stderr.count("\n") == 1 and "Traceback" not in completed.stderr


CLI_CASES = {
    "unknown-scenario": (["simulate", "--scenario", "nope", "--csv", "out.csv"], ["--scenario", "'nope'", "'paper'"]),
    "unknown-engine": (["simulate", "--engine", "slow", "--csv", "out.csv"], ["--engine", "'slow'", "'fast'"]),
    "csv-folder-missing": (["simulate", "--csv", "no/such/folder/out.csv"], ["--csv", "does not exist"]),
    "csv-is-a-folder": (["simulate", "--csv", "."], ["cannot write", "Is a directory"]),
    "missing-csv": (["simulate"], ["required", "--csv"]),
    "bad-flag": (["simulate", "--csv", "out.csv", "--bogus"], ["unrecognized", "--bogus"]),
    "no-command": ([], ["required", "command"]),
}


@pytest.mark.parametrize("case", CLI_CASES)
def test_cli_bad_arguments_exit_2_with_one_line(tmp_path, case):
    arguments, fragments = CLI_CASES[case]
    completed = run(*arguments, cwd=tmp_path)
    assert completed.returncode == 2, completed
    assert "Traceback" not in completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1, completed.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    assert not (tmp_path / "out.csv").exists()


def test_cli_plot_with_an_unknown_image_format_exits_2_with_one_line(tmp_path):
    completed = run("simulate", "--csv", "out.csv", "--plot", "figure.txt", cwd=tmp_path)
    assert completed.returncode == 2 and "Traceback" not in completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1


def test_cli_good_arguments_succeed(tmp_path):
    """The control case: the same command with valid arguments exits 0 and writes every sample."""
    completed = run("simulate", "--scenario", "paper", "--csv", "out.csv", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr == ""
    assert len((tmp_path / "out.csv").read_text().splitlines()) == paper_scenario().n_samples + 1


def test_cli_leaves_the_callers_backend_alone(tmp_path):
    import matplotlib

    from twolink_lib.cli import main

    before = matplotlib.get_backend()
    assert main(["simulate", "--csv", str(tmp_path / "c.csv"), "--plot", str(tmp_path / "c.png")]) == 0
    assert matplotlib.get_backend() == before


# --- issue 11: paths that loop, fill up or coincide, and writes that fail half-way --------

def one_line_error(completed):
    assert completed.returncode == 2, completed
    assert "Traceback" not in completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1, completed.stderr
    return lines[0]


@pytest.mark.parametrize("target", ["loop/out.csv", "loop"])
def test_a_symlink_loop_exits_2_with_one_line(tmp_path, target):
    (tmp_path / "loop").symlink_to("loop")
    line = one_line_error(run("simulate", "--csv", target, cwd=tmp_path))
    assert f"--csv {target}: cannot resolve the path" in line


def test_a_full_device_names_the_file_not_none(tmp_path):
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    line = one_line_error(run("simulate", "--csv", "/dev/full", cwd=tmp_path))
    assert line.endswith("cannot write /dev/full: No space left on device")
    assert "None" not in line


@pytest.mark.parametrize("plot", ["same.png", "./same.png", "link.png", "hard.png"])
def test_csv_and_plot_on_one_file_are_refused(tmp_path, plot):
    (tmp_path / "same.png").write_text("keep me")
    (tmp_path / "link.png").symlink_to("same.png")
    os.link(tmp_path / "same.png", tmp_path / "hard.png")
    line = one_line_error(run("simulate", "--csv", "same.png", "--plot", plot, cwd=tmp_path))
    assert "are the same file" in line
    assert (tmp_path / "same.png").read_text() == "keep me"


def test_a_write_that_fails_half_way_leaves_the_old_csv_and_no_temporary(tmp_path, monkeypatch, paper_result):
    import twolink_lib.cli as cli

    target = tmp_path / "out.csv"
    target.write_text("the previous run\n")
    rows = cli._rows(paper_result)

    def half_then_fail(result):
        yield from rows[:500]
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli, "_rows", half_then_fail)
    with pytest.raises(OSError):
        cli.write_csv(paper_result, target)
    assert target.read_text() == "the previous run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_written_files_get_ordinary_permissions(tmp_path):
    assert main(["simulate", "--csv", str(tmp_path / "a.csv"), "--plot", str(tmp_path / "a.png")]) == 0
    umask = os.umask(0)
    os.umask(umask)
    for name in ("a.csv", "a.png"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.png"]


# --- issue 21: what is not a regular file, a format that cannot be drawn, names the user never gave ------

def in_process_error(capsys, *arguments):
    """main() in this process: exit status 2, one line on stderr, which is returned."""
    assert main(list(arguments)) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_a_pipe_that_nothing_reads_is_refused_at_once(tmp_path):
    os.mkfifo(tmp_path / "pipe.csv")
    completed = subprocess.run([sys.executable, "-m", "twolink_lib", "simulate", "--csv", "pipe.csv"], cwd=tmp_path,
                               capture_output=True, text=True, timeout=120)   # it used to block for ever
    line = one_line_error(completed)
    assert line.endswith("cannot write pipe.csv: it is a named pipe that no process is reading")


def test_a_pipe_that_a_process_reads_gets_every_row(tmp_path):
    os.mkfifo(tmp_path / "pipe.csv")
    with open(tmp_path / "read.txt", "w") as copy:   # a file, not a pipe to us: cat must never wait for us
        reader = subprocess.Popen(["cat", "pipe.csv"], cwd=tmp_path, stdout=copy)
        completed = subprocess.run([sys.executable, "-m", "twolink_lib", "simulate", "--csv", "pipe.csv"],
                                   cwd=tmp_path, capture_output=True, text=True, timeout=120)
        reader.wait(timeout=60)
    rows = (tmp_path / "read.txt").read_text().splitlines()
    assert completed.returncode == 0, completed.stderr
    assert len(rows) == paper_scenario().n_samples + 1 and tuple(rows[0].split(",")) == CSV_COLUMNS


def test_a_socket_is_refused(tmp_path, capsys):
    import socket

    with socket.socket(socket.AF_UNIX) as server:
        server.bind(str(tmp_path / "socket.csv"))
        line = in_process_error(capsys, "simulate", "--csv", str(tmp_path / "socket.csv"))
    assert line.endswith("socket.csv: it is a socket, not a file")


def test_a_format_that_cannot_be_drawn_here_leaves_nothing_written(tmp_path, capsys, monkeypatch):
    # pgf needs a LaTeX system; make sure it is missing whatever this machine has.
    monkeypatch.setenv("PATH", str(tmp_path / "no-tex-here"))
    line = in_process_error(capsys, "simulate", "--csv", str(tmp_path / "out.csv"), "--plot", str(tmp_path / "x.pgf"))
    assert "--plot" in line and "x.pgf: cannot draw a .pgf figure here:" in line and "xelatex" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_long_file_name_is_written_and_one_too_long_names_its_length(tmp_path, capsys):
    longest = os.pathconf(tmp_path, "PC_NAME_MAX")
    name = "r" * (longest - 4 - 3) + ".csv"   # fits, though the temporary next to it would not have
    assert main(["simulate", "--csv", str(tmp_path / name)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    capsys.readouterr()
    too_long = "r" * longest + ".csv"
    line = in_process_error(capsys, "simulate", "--csv", str(tmp_path / too_long))
    assert f"the file name is {longest + 4} bytes long, and this folder allows at most {longest}" in line
    assert ".part" not in line


def test_a_nul_in_a_path_is_named(tmp_path, capsys):
    line = in_process_error(capsys, "simulate", "--csv", str(tmp_path / "a\x00b.csv"))
    assert line.endswith("a\\x00b.csv: a path cannot contain a NUL character") and "\x00" not in line
