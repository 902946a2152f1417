"""`assemblyrl bench` refuses bad input in one line, exit code 2, before any job runs, and
leaves what is already on disk alone."""

from __future__ import annotations

import sys

import pytest

from assemblyrl.cli import main


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--backend", "slurm"], "backend"),
        (["--ray-address", "10.0.0.1:6379"], "--ray-address needs --backend ray"),
        (["--workers", "0"], "--workers"),
        (["--workers=-2"], "--workers"),
    ],
)
def test_bad_options(args, message, tmp_path, capsys):
    assert main(["bench", "--quick", "--out", str(tmp_path / "b"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("assemblyrl: error:") and message in err and "\n" not in err
    assert not (tmp_path / "b").exists()


def test_a_folder_of_other_files_is_refused_and_left_alone(tmp_path, capsys):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    assert main(["bench", "--quick", "--out", str(folder)]) == 2
    assert "holds files and no bench" in capsys.readouterr().err
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]


def test_a_folder_of_the_other_grid_is_refused(tmp_path, capsys):
    folder = tmp_path / "b"
    folder.mkdir()
    (folder / "bench.json").write_text('{"grid": "full"}')
    assert main(["bench", "--quick", "--out", str(folder)]) == 2
    assert "holds the full grid's jobs, not the quick one" in capsys.readouterr().err


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    path = tmp_path / "file"
    path.write_text("x")
    assert main(["bench", "--quick", "--out", str(path)]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert path.read_text() == "x"


def test_ray_missing_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as without the extra
    assert main(["bench", "--quick", "--backend", "ray", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "ray" in err and "pip install" in err


def test_a_second_bench_in_a_running_ones_folder_is_refused(tmp_path, capsys):
    import fcntl

    folder = tmp_path / "b"
    folder.mkdir()
    (folder / "bench.json").write_text('{"grid": "quick"}')
    with open(folder / ".lock", "a") as held:  # as the running bench holds it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert main(["bench", "--quick", "--out", str(folder)]) == 2
    assert "another bench is running there" in capsys.readouterr().err
    assert not (folder / "jobs").exists()
