"""The README and docs/*.md: links resolve, the README stays short, and quoted numbers are tied.

A measured number in the docs is written with an HTML comment right after it that names the
committed file it comes from and how to read it::

    12.9<!-- results/methods.csv: robot=panda,structure=tower,method=qlearning -> time_s --> s

The source is a CSV (a list of rows), a JSON file, or a glob (the list of matching files). Each
step after ``:`` is separated by ``->`` and is one of: a key of a mapping, an index of a list,
``k=v,k2=v2`` (the one row whose fields equal those values), ``len`` (a length), ``sum(k)`` (a
column's sum), ``*F`` or ``/F`` (times or over F: ``*100`` for a fraction quoted as a
percentage, ``/3600`` for seconds quoted as hours). The
value is formatted with as many decimals as the doc writes (and thousands commas if the doc
uses them), and must equal the doc's text: editing the number or changing the results file
fails here.

Pasted command output is tied the same way: ``<!-- output: FILE -->`` on the line before a fenced
block means every line of the block (``...`` skips) appears, in order, in the committed capture
FILE.
"""

from __future__ import annotations

import csv
import glob
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TIE = re.compile(r"(?P<num>-?\d[\d,]*(?:\.\d+)?)?<!-- (?P<src>[\w./*-]+\.\w+): (?P<path>.+?) -->")
OUTPUT = re.compile(r"<!-- output: (?P<src>\S+) -->\n```\w*\n(?P<body>.*?)\n```", re.S)
LINK = re.compile(r"!?\[[^\]]*\]\((?P<target>[^)\s]+)\)")
README_MAX_LINES = 300


def _rel(doc: Path) -> str:
    return str(doc.relative_to(ROOT))


def _load(src: str):
    """A committed results file as plain values: CSV rows, JSON, or a glob's file list."""
    if "*" in src:
        return sorted(glob.glob(str(ROOT / src)))
    path = ROOT / src
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    return json.loads(path.read_text())


def _step(value, step: str):
    if step == "len":
        return len(value)
    if m := re.fullmatch(r"sum\((\w+)\)", step):
        return sum(float(row[m.group(1)]) for row in value)
    if step.startswith("*"):
        return float(value) * float(step[1:])
    if step.startswith("/"):
        return float(value) / float(step[1:])
    if isinstance(value, list) and "=" in step:
        want = dict(pair.split("=", 1) for pair in step.split(","))
        rows = [r for r in value if all(str(r.get(k)) == v for k, v in want.items())]
        assert len(rows) == 1, f"{step!r} matches {len(rows)} rows, not 1"
        return rows[0]
    if isinstance(value, list):
        return value[int(step)]
    return value[step]


def read_value(src: str, path: str) -> float:
    """The number at ``path`` in the committed file ``src`` (see the module docstring)."""
    value = _load(src)
    for step in (s.strip() for s in path.split("->")):
        value = _step(value, step)
    return float(value)


def formatted(value: float, like: str) -> str:
    """``value`` written the way ``like`` is: its decimals, its thousands commas."""
    decimals = len(like.split(".")[1]) if "." in like else 0
    text = f"{value:,.{decimals}f}" if "," in like else f"{value:.{decimals}f}"
    return "0" if text == "-0" else text


def ties(doc: Path) -> list[tuple[str, str, str]]:
    return [(m["num"] or "", m["src"], m["path"]) for m in TIE.finditer(doc.read_text())]


def test_the_mechanism_reads_and_formats():
    assert formatted(12.9432, "12.9") == "12.9"
    assert formatted(3032, "3,032") == "3,032"
    assert formatted(-323.58, "-323.6") == "-323.6"
    assert read_value("results/methods.csv", "robot=panda,structure=tower,method=qlearning -> runs")
    with pytest.raises(AssertionError, match="matches 0 rows"):
        read_value("results/methods.csv", "robot=nobody -> runs")


def test_some_numbers_are_tied():
    # the tests below pass vacuously if the comments were all lost in an edit
    assert sum(len(ties(doc)) for doc in DOCS) > 100


@pytest.mark.parametrize("doc", DOCS, ids=_rel)
def test_quoted_numbers_equal_their_results_files(doc):
    wrong = []
    for num, src, path in ties(doc):
        assert num, f"{_rel(doc)}: a tie to {src}: {path} with no number right before it"
        assert (ROOT / src).exists() or "*" in src, f"{_rel(doc)}: {src} is not in the repository"
        want = formatted(read_value(src, path), num)
        if want != num:
            wrong.append(f"{num} (the file says {want}: {src}: {path})")
    assert not wrong, f"{_rel(doc)}: " + "; ".join(wrong)


@pytest.mark.parametrize("doc", DOCS, ids=_rel)
def test_pasted_output_is_in_its_capture(doc):
    for m in OUTPUT.finditer(doc.read_text()):
        capture = (ROOT / m["src"]).read_text().splitlines()
        at = 0
        for line in m["body"].splitlines():
            if line.strip() == "...":
                continue
            assert line in capture[at:], f"{_rel(doc)}: {line!r} is not in {m['src']} (in order)"
            at = capture.index(line, at) + 1


def anchors(page: Path) -> set[str]:
    """The #anchors GitHub gives a page's headings: lower case, punctuation dropped, - for space."""
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    titles = re.findall(r"^#+ (.+)$", text, re.M)
    return {re.sub(r"[^\w\- ]", "", t.strip().lower()).replace(" ", "-") for t in titles}


@pytest.mark.parametrize("doc", DOCS, ids=_rel)
def test_relative_links_and_images_resolve(doc):
    missing = []
    for m in LINK.finditer(doc.read_text()):
        target, _, anchor = m["target"].partition("#")
        if re.match(r"[a-z]+:", target):
            continue  # a web address
        page = (doc.parent / target).resolve() if target else doc
        if not page.exists():
            missing.append(target)
        elif anchor and page.suffix == ".md" and anchor not in anchors(page):
            missing.append(m["target"])
    assert not missing, f"{_rel(doc)}: {missing}"


def test_readme_is_short_and_starts_with_two_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= README_MAX_LINES
    block = re.search(r"```sh\n(.*?)\n```", text, re.S)
    assert block, "README.md has no ```sh block"
    run, test = block.group(1).splitlines()
    assert run.endswith("assemblyrl run")
    # the second is what CI runs after installing (.ci/run ends with the same test command)
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert test.endswith("&& " + ci[-1]) and ci[-1] == "pytest -q"
