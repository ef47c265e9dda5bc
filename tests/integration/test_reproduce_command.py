"""`python -m app reproduce --quick` end to end, in this process: it writes the page and results.json
atomically, records what made them, and its rows follow from its own numbers (the committed full
report's content is checked in tests/unit/test_reproduce.py)."""

import hashlib
import re

import pytest

from app.cli import main
from app.reproduce import default_recordings
from tests.unit.test_reproduce import check_rows, read_report


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    assert main(["reproduce", "--out", str(out), "--quick"]) == 0
    return read_report(out)


def test_the_command_writes_both_files(report):
    """`python -m app reproduce --quick` writes a whole page and results.json, and nothing else."""
    out, results, page = report
    assert results["quick"] is True and results["command"].endswith("--quick")
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "results.json"]  # atomic: no parts left


def test_the_quick_runs_rows_follow_from_its_numbers(report):
    """The quick run's tables are its own numbers, by the operations they name."""
    check_rows(report[1])


def test_the_report_records_what_made_it(report):
    """results.json names its commit and digests the modules it imported and the recordings it read."""
    _, results, _ = report
    record = results["provenance"]
    assert record["commit"] is None or re.fullmatch(r"[0-9a-f]{40}", record["commit"])
    files = record["files"]
    for name in ("app/reproduce/report.py", "app/splines/solve.py", "app/fixture/phase.py", "app/robot/model.py",
                 "recordings/obstacle_course_synthetic.csv", "recordings/tilted_welding_synthetic.csv"):  # fmt: skip
        assert name in files, name
    assert not any(name.startswith(("app/gui/", "app/api/")) for name in files)
    root = default_recordings().parent
    for name, recorded in files.items():
        assert hashlib.sha256((root / name).read_bytes()).hexdigest() == recorded, name
