"""Property: for any argument vector and any file contents, every command either succeeds or
exits 2 with one error line on stderr, never a traceback.

Argument vectors mix valid and invalid options (numbers with nan, inf, negative and huge
values; names that exist or not; paths that exist, are missing, are folders, files, or lie
under a file) and the files they name hold generated contents (structures, images, calibration
models, demonstration CSVs: valid, garbage, empty, truncated). Valid vectors really run, so
the valid values are kept cheap (a 2-block tower, 5 calibration samples, a few Q-learning
episodes). Examples are derandomised so CI sees the same vectors every time;
ASSEMBLYRL_PROPERTY_EXAMPLES raises the count for a longer local search.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import struct
import sys
import tempfile
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from assemblyrl.cli import main

EXAMPLES = int(os.environ.get("ASSEMBLYRL_PROPERTY_EXAMPLES", "25"))
SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=EXAMPLES <= 25,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

GATE = Path(__file__).resolve().parents[1].joinpath("examples", "gate.yaml").read_text()
TOWER1 = "name: t\nslots:\n  - {id: a, position: [0, -0.02, 0.0075], yaw_deg: 0}\n"

NUMBERS = st.one_of(
    st.sampled_from(["0", "1", "-1", "nan", "inf", "-inf", "1e308", "x", "", "2.5", "-0"]),
    st.sampled_from([str(2**63 - 1), str(2**63), str(2**64 + 7), "1" * 40]),
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


def _png(width: int, height: int) -> bytes:
    image = np.full((height, width, 3), 40, np.uint8)
    cv2.rectangle(image, (width // 4, height // 3), (width // 2, height // 2), (220, 220, 220), -1)
    return cv2.imencode(".png", image)[1].tobytes()


def _huge_png_header(width: int = 20000, height: int = 20000) -> bytes:
    """A PNG whose header claims a huge frame (its pixel data is missing)."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    crc = struct.pack(">I", zlib.crc32(chunk))
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", len(ihdr)) + chunk + crc


def _model_json() -> str:
    coefficients = [[0.0008, 0.0, -0.25], [0.0, -0.0008, 0.19]]
    return json.dumps({"kind": "linear", "format_version": 1, "coefficients": coefficients})


def _demos_csv(rows: int = 12) -> str:
    rng = np.random.default_rng(0)
    lines = ["x_px,y_px,dx_m,dy_m"]
    for x, y in rng.uniform(50, 600, (rows, 2)):
        lines.append(f"{x:.2f},{y:.2f},{0.0008 * x - 0.25:.5f},{-0.0008 * y + 0.19:.5f}")
    return "\n".join(lines) + "\n"


def _variants(valid: str | bytes) -> st.SearchStrategy:
    """Valid contents, a prefix of them (truncated), nothing, or garbage."""
    as_bytes = valid.encode() if isinstance(valid, str) else valid
    return st.one_of(
        st.just(as_bytes),
        st.integers(1, max(1, len(as_bytes) - 1)).map(lambda n: as_bytes[:n]),
        st.just(b""),
        st.binary(max_size=64),
        st.text(max_size=80).map(str.encode),
        st.recursive(
            st.none() | st.booleans() | st.floats() | st.text(max_size=5),
            lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner),
            max_leaves=6,
        ).map(lambda v: json.dumps(v).encode()),
    )


CONTENTS = {
    "structure.yaml": st.one_of(_variants(GATE), _variants(TOWER1)),
    "image.png": st.one_of(
        st.just(_png(64, 48)), _variants(_png(640, 480)), st.just(_huge_png_header())
    ),
    "model.json": _variants(_model_json()),
    "demos.csv": _variants(_demos_csv()),
}

#: how a path option is filled in: an existing generated file, or a troublesome path
PATH_KINDS = ["file", "file", "missing", "folder", "under-a-file", "empty-folder"]


def _path(root: Path, kind: str, name: str) -> str:
    return {
        "file": str(root / "in" / name),
        "missing": str(root / "nowhere" / name),
        "folder": str(root / "in"),
        "under-a-file": str(root / "in" / "structure.yaml" / name),
        "empty-folder": str(root / "empty"),
    }[kind]


@st.composite
def inputs(draw, name: str):
    return (name, draw(st.sampled_from(PATH_KINDS)))


@st.composite
def outputs(draw, name: str):
    kind = draw(st.sampled_from(["new", "new", "existing", "folder", "under-a-file"]))
    return ("out:" + name, kind)


def _options(draw, table: dict[str, st.SearchStrategy]) -> list:
    chosen = draw(st.lists(st.sampled_from(sorted(table)), unique=True, max_size=len(table)))
    argv = []
    for option in chosen:
        value = draw(table[option])
        argv += [option] if value is True else [option, value]
    if draw(st.integers(0, 15)) == 0:
        argv.append(draw(st.sampled_from(["--bogus", "stray", "--seed"])))
    return argv


def _choice(*names: str) -> st.SearchStrategy:
    return st.sampled_from(names)


STRUCTURES = st.one_of(
    _choice("tower:1", "tower:1", "castle", "tower:0", "tower:x", "wall:2x2", "tower:99"),
    inputs("structure.yaml"),
)
CHEAP_SEEDS = st.one_of(_choice("0", "1"), NUMBERS)

#: cheap values for options whose defaults are expensive; generated options come after and win
BASE = {
    "run": ["--structure", "tower:1", "--state", "truth"],
    "detect": [],
    "calibrate": ["--samples", "5"],
    "plan": ["--structure", "tower:1"],
    "train": ["--structure", "tower:1", "--episodes", "3"],
    "compare": ["--structure", "tower:1", "--layouts", "1", "--planners", "fixed"],
}

COMMANDS = {
    "run": {
        "--structure": STRUCTURES,
        "--state": _choice("truth", "truth", "vision", "oracle"),
        "--planner": _choice("fixed", "random", "clever"),
        "--detector": _choice("fast", "paper", "sharp"),
        "--calibration": inputs("model.json"),
        "--seed": CHEAP_SEEDS,
        "--episodes": _choice("1", "0", "-2", "x", "1000000"),
        "--tolerance-mm": NUMBERS,
        "--tolerance-deg": NUMBERS,
        "--out": outputs("run"),
        "--overwrite": st.just(True),
        "--video": st.one_of(outputs("v.gif"), st.just("v.mp4")),
        "--picture": st.one_of(outputs("p.png"), st.just("p.jpg")),
        "--json": st.just(True),
    },
    "detect": {
        "image": inputs("image.png"),
        "--overlay": st.one_of(outputs("o.png"), st.just("o.bmp"), inputs("image.png")),
        "--fast": st.just(True),
        "--json": st.just(True),
    },
    "calibrate": {
        "--samples": st.one_of(_choice("5", "4", "-1", "1000000000"), NUMBERS),
        "--seed": NUMBERS,
        "--demos": inputs("demos.csv"),
        "--model": _choice("linear", "homography", "cubic"),
        "--out": outputs("m.json"),
        "--plot": outputs("plots"),
        "--save-demos": outputs("d.csv"),
        "--fast": st.just(True),
        "--json": st.just(True),
    },
    "plan": {
        "--structure": STRUCTURES,
        "--seed": CHEAP_SEEDS,
        "--planner": _choice("fixed", "optimal", "greedy", "clever"),
        "--json": st.just(True),
    },
    "train": {
        "--structure": STRUCTURES,
        "--seed": _choice("0", "-1", "nan"),
        "--episodes": _choice("3", "0", "-5", "x"),
        "--out": outputs("train"),
        "--json": st.just(True),
    },
    "compare": {
        "--structure": STRUCTURES,
        "--layouts": _choice("1", "0", "-1", "x", "100000000"),
        "--seed": CHEAP_SEEDS,
        "--planners": _choice("fixed", "", ",", "fixed,fixed", "clever", "fixed,random"),
        "--out": outputs("c.json"),
        "--json": st.just(True),
    },
}


def _materialise(root: Path, argv: list, files: dict[str, bytes]) -> list[str]:
    """Write the generated files and turn path placeholders into real paths."""
    (root / "in").mkdir()
    (root / "empty").mkdir()
    (root / "existing").mkdir()
    for name, data in files.items():
        (root / "in" / name).write_bytes(data)
    result = []
    for arg in argv:
        if isinstance(arg, tuple):
            name, kind = arg
            if name.startswith("out:"):
                name = name[4:]
                kind = {"new": "missing", "existing": "file", "folder": "empty-folder"}.get(
                    kind, kind
                )
                if kind == "file":
                    (root / "in" / name).write_bytes(b"earlier")
            arg = _path(root, kind, name)
        result.append(arg)
    return result


def _check_outcome(code: int, stderr: str) -> None:
    assert "Traceback" not in stderr, stderr
    assert code in (0, 2), (code, stderr)
    errors = [line for line in stderr.splitlines() if line.startswith("assemblyrl: error:")]
    if code == 2:
        assert len(errors) == 1, stderr
        last = [line for line in stderr.splitlines() if line.strip()][-1]
        assert last == errors[0], stderr
    else:
        assert not errors, stderr


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One cost and calibration cache for all examples, so valid runs stay cheap."""
    return tmp_path_factory.mktemp("cache")


@contextlib.contextmanager
def _captured(root: Path):
    """Capture stdout and stderr at the file-descriptor level (`--json` moves fd 1 itself)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    files = {fd: open(root / f"fd{fd}.txt", "w+") for fd in (1, 2)}  # noqa: SIM115
    streams = (sys.stdout, sys.stderr)
    try:
        for fd, handle in files.items():
            os.dup2(handle.fileno(), fd)
        sys.stdout = io.TextIOWrapper(os.fdopen(os.dup(1), "wb"), write_through=True)
        sys.stderr = io.TextIOWrapper(os.fdopen(os.dup(2), "wb"), write_through=True)
        yield files
    finally:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
            stream.close()
        sys.stdout, sys.stderr = streams
        for fd, dup in saved.items():
            os.dup2(dup, fd)
            os.close(dup)


def _run(command: str, argv: list, files: dict[str, bytes]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        args = [command, *BASE[command], *_materialise(root, argv, files)]
        saved = os.getcwd()
        os.chdir(root)  # default run folders land in the temporary folder
        try:
            with _captured(root) as captured:
                code = main(args)
        finally:
            os.chdir(saved)
        stdout, stderr = ((root / f"fd{fd}.txt").read_text() for fd in (1, 2))
        for handle in captured.values():
            handle.close()
        _check_outcome(code, stderr)
        if code == 0 and "--json" in args:
            assert len(stdout.strip().splitlines()) == 1, stdout
            json.loads(stdout)  # strict JSON, one object


@st.composite
def vectors(draw, command: str):
    table = dict(COMMANDS[command])
    positional = table.pop("image", None)
    argv = ([draw(positional)] if positional is not None else []) + _options(draw, table)
    files = {name: draw(strategy) for name, strategy in CONTENTS.items()}
    return argv, files


@pytest.mark.sim
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_succeeds_or_exits_2_with_one_line(command, cache, monkeypatch):
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(cache))

    @SETTINGS
    @given(vectors(command))
    def check(vector):
        argv, files = vector
        _run(command, argv, files)

    check()
