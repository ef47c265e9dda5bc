"""The shipped report says which commit and files made it, and goes stale when any of them changes."""

import json
from pathlib import Path

from app.reproduce import changed_files, git_changes
from app.reproduce.provenance import REPO_ROOT, digest

REPORT = REPO_ROOT / "docs" / "reproduction" / "results.json"


def test_the_shipped_report_is_not_stale():
    """Every file the shipped docs/reproduction run depended on still has the digest it had then."""
    results = json.loads(REPORT.read_text(encoding="utf-8"))
    assert "provenance" in results, (
        "docs/reproduction/results.json records no provenance: it was made by an older reproduction; "
        "regenerate it with `python -m app reproduce --out docs/reproduction`"
    )
    record = results["provenance"]
    assert record["files"], "the report lists no files it depended on"
    changed = changed_files(record)
    assert not changed, (
        f"docs/reproduction is stale: made at commit {record['commit']}, and since then these files changed: "
        + ", ".join(changed)
        + ("\n" + git_changes(record, changed) if git_changes(record, changed) else "")
        + "\nregenerate it with `python -m app reproduce --out docs/reproduction`"
    )


def test_a_changed_file_is_named(tmp_path: Path):
    """Against a copy of two files, editing one (or deleting the other) names exactly that file."""
    for name, text in (("app/a.py", "x = 1\n"), ("recordings/b.csv", "t,x\n0,1\n")):
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    record = {"commit": None, "files": {n: digest(tmp_path / n) for n in ("app/a.py", "recordings/b.csv")}}
    assert changed_files(record, tmp_path) == []
    (tmp_path / "app/a.py").write_text("x = 2\n")
    assert changed_files(record, tmp_path) == ["app/a.py"]
    (tmp_path / "recordings/b.csv").unlink()
    assert changed_files(record, tmp_path) == ["app/a.py", "recordings/b.csv"]
