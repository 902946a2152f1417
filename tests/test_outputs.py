import json
import math
import os
import subprocess
import sys

import pytest

from assemblyrl.errors import ConfigError
from assemblyrl.outputs import (
    LOCK_FILE,
    RunDirectory,
    atomic_write_json,
    check_output_dir,
    check_output_file,
    distinct_outputs,
    dumps,
)

needs_non_root = pytest.mark.skipif(
    hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders"
)


def test_json_is_strict_non_finite_numbers_become_null(tmp_path):
    value = {"a": math.nan, "b": [math.inf, 1.5], "c": (-math.inf,)}
    text = dumps(value)
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [None, 1.5], "c": [None]}
    path = atomic_write_json(tmp_path / "r.json", value)
    json.loads(path.read_text(), parse_constant=lambda name: pytest.fail(name))


def test_output_file_under_a_file_is_refused_naming_the_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match="is a file, not a folder"):
        check_output_file(blocker / "sub" / "v.gif", "--video", ".gif")
    assert blocker.read_text() == "x"


def test_output_file_that_is_a_folder_or_has_the_wrong_suffix_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        check_output_file(tmp_path, "--picture")
    with pytest.raises(ConfigError, match=r"\.png"):
        check_output_file(tmp_path / "a.jpg", "--picture", ".png")


def test_output_file_in_missing_folders_is_accepted_and_nothing_is_created(tmp_path):
    target = tmp_path / "a" / "b" / "c.png"
    assert check_output_file(target, "--picture", ".png") == target
    assert not (tmp_path / "a").exists()


@needs_non_root
def test_read_only_folder_is_refused(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(ConfigError, match="cannot write"):
            check_output_dir(folder / "run", "--out")
        with pytest.raises(ConfigError, match="cannot write"):
            check_output_file(folder / "x.png", "--overlay", ".png")
    finally:
        folder.chmod(0o755)


def test_output_dir_that_is_a_file_is_refused(tmp_path):
    path = tmp_path / "f"
    path.write_text("")
    with pytest.raises(ConfigError, match="not a folder"):
        check_output_dir(path, "--out")


def test_two_options_naming_one_file_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="both name"):
        distinct_outputs([("--video", tmp_path / "x"), ("--picture", tmp_path / "." / "x")])
    distinct_outputs([("--video", tmp_path / "x"), ("--picture", None)])


def test_non_empty_run_folder_is_refused_without_overwrite(tmp_path):
    (tmp_path / "results.json").write_text("{}")
    with pytest.raises(ConfigError, match="--overwrite"):
        RunDirectory(tmp_path, ["results.json"])
    assert (tmp_path / "results.json").read_text() == "{}"


def test_overwrite_removes_the_previous_runs_files_and_nothing_else(tmp_path):
    (tmp_path / "results.json").write_text("{}")
    (tmp_path / "overlays").mkdir()
    (tmp_path / "overlays" / "seed-7.png").write_bytes(b"old")
    (tmp_path / "notes.txt").write_text("mine")
    folder = RunDirectory(tmp_path, ["results.json", "overlays"], overwrite=True)
    assert (tmp_path / "overlays" / "seed-7.png").exists()  # nothing removed before start
    folder.start()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [LOCK_FILE, "notes.txt", "results.json"]
    assert (tmp_path / "results.json").read_text() == ""  # claimed afresh for the new run


def test_jsonl_lines_are_appended_and_readable(tmp_path):
    folder = RunDirectory(tmp_path / "run", [])
    folder.start()
    folder.append_jsonl("e.jsonl", {"seed": 1, "x": math.nan})
    folder.append_jsonl("e.jsonl", {"seed": 2})
    lines = (tmp_path / "run" / "e.jsonl").read_text().splitlines()
    assert [json.loads(line)["seed"] for line in lines] == [1, 2]
    assert json.loads(lines[0])["x"] is None


def test_two_runs_never_share_a_folder(tmp_path):
    first = RunDirectory(tmp_path / "run", ["episodes.jsonl"])
    second = RunDirectory(tmp_path / "run", ["episodes.jsonl"])  # checked while still empty
    first.start()
    with pytest.raises(ConfigError, match="another run is writing there"):
        second.start()


def test_overwrite_waits_for_no_run_it_refuses_one_still_writing_and_removes_nothing(tmp_path):
    # run --out X &, then run --out X --overwrite: X kept two runs' halves; now the second is
    # refused while the first writes, and may go once the first has ended
    first = RunDirectory(tmp_path / "run", ["episodes.jsonl", "results.json"])
    first.start()
    first.append_jsonl("episodes.jsonl", {"seed": 0})
    second = RunDirectory(tmp_path / "run", ["episodes.jsonl", "results.json"], overwrite=True)
    with pytest.raises(ConfigError, match="another run is writing there"):
        second.start()
    assert (tmp_path / "run" / "episodes.jsonl").read_text().count("seed") == 1
    first.release()
    assert second.start() == tmp_path / "run"
    assert (tmp_path / "run" / "episodes.jsonl").read_text() == ""  # the second run's now


def test_another_process_holding_the_folder_is_refused_and_its_end_frees_it(tmp_path):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from assemblyrl.outputs import RunDirectory; "
            f"d = RunDirectory({str(tmp_path / 'run')!r}, ['episodes.jsonl']); d.start(); "
            "print('started', flush=True); sys.stdin.read()",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "started"
    with pytest.raises(ConfigError, match="another run is writing there"):
        RunDirectory(tmp_path / "run", ["episodes.jsonl"], overwrite=True).start()
    holder.communicate("")  # the holder ends (a crash would free it alike)
    assert RunDirectory(tmp_path / "run", ["episodes.jsonl"], overwrite=True).start()


def test_a_finished_runs_lock_file_is_not_a_file_of_its_own(tmp_path):
    folder = RunDirectory(tmp_path / "run", ["episodes.jsonl"])
    folder.start()
    folder.release()
    (tmp_path / "run" / "episodes.jsonl").unlink()  # only the lock file is left
    RunDirectory(tmp_path / "run", ["episodes.jsonl"]).start()  # an empty folder: no refusal


def test_a_default_folder_taken_meanwhile_is_replaced_by_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = RunDirectory(None, ["episodes.jsonl"])
    second = RunDirectory(None, ["episodes.jsonl"])
    assert first.path == second.path  # both chose the same name in the same second
    first.start()
    second.start()
    assert second.path != first.path and second.path.parent == first.path.parent
    assert (second.path / "episodes.jsonl").exists()


def test_the_default_folder_is_not_called_an_option(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").write_text("a file")
    with pytest.raises(ConfigError, match=r"^the default run folder runs/"):
        RunDirectory(None, ["episodes.jsonl"])
