"""Defaults declared once: the mains frequency, the take rate, the ports and the time budgets.

Each is a named constant in the lowest module that owns it; every other module imports it. These
tests read app/ as text and name every file:line where one of them is written as a literal default
again (a second ``mains_hz: float = 50.0`` would drift from the first the day one of them changes).
"""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# concept -> (the declaring module, the constants declared there, the patterns of a literal default)
_NUMBER = r"(?:\.0*)?\b"
RULES = {
    "mains frequency (50 Hz)": (
        "app/semg/filters.py",
        ("MAINS_HZ", "DEFAULT_MAINS_HZ"),
        [
            rf"(?i)\bmains\w*\"?\s*(?::\s*float\s*)?[=,]\s*(?:default\s*=\s*)?50{_NUMBER}",
            rf"(?i)\bmains\w*\b[^\n]*?\bdefault\s*=\s*50{_NUMBER}",
            rf"\breturn\s+50{_NUMBER}",
        ],
    ),
    "take rate (100 Hz)": (
        "app/demonstration.py",
        ("DEMONSTRATION_RATE_HZ",),
        [rf"(?i)rate\w*\s*(?::\s*float\s*)?=\s*100{_NUMBER}"],
    ),
    "time budget (20, 30, 60 s)": (
        "app/splines/config.py",
        ("TIME_BUDGET_S", "HTTP_TIME_BUDGET_S", "SCENE_TIME_BUDGET_S"),
        [rf"(?i)(?:budget|wait)\w*\s*(?::\s*float\s*)?=\s*(?:parameter\(\s*)?(?:20|30|60){_NUMBER}"],
    ),
}
PORTS = ("app/security.py", ("PAGE_PORT", "SCENE_PORT"), {8000, 8080})


def _declaring_lines(text: str, names: tuple[str, ...]) -> set[int]:
    """The lines (1-based) that assign one of the names at module level."""
    return {
        number
        for number, line in enumerate(text.splitlines(), 1)
        if any(re.match(rf"{name}\s*(?::[^=]*)?=", line) for name in names)
    }


def _sources(root: Path) -> list[tuple[str, str]]:
    return [
        (path.relative_to(root).as_posix(), path.read_text(encoding="utf-8"))
        for path in sorted((root / "app").rglob("*.py"))
    ]


def literal_defaults(root: Path) -> dict[str, list[str]]:
    """Every file:line under root/app where a declared default is written as a literal, by concept."""
    found: dict[str, list[str]] = {concept: [] for concept in [*RULES, "ports (8000, 8080)"]}
    for relative, text in _sources(root):
        for concept, (home, names, patterns) in RULES.items():
            allowed = _declaring_lines(text, names) if relative == home else set()
            for pattern in patterns:
                for match in re.finditer(pattern, text):
                    line = text.count("\n", 0, match.end()) + 1
                    if line not in allowed:
                        found[concept].append(f"{relative}:{line}: {text.splitlines()[line - 1].strip()}")
        home, names, ports = PORTS
        allowed = _declaring_lines(text, names) if relative == home else set()
        for token in tokenize.generate_tokens(io.StringIO(text).readline):
            if (
                token.type == tokenize.NUMBER
                and token.string in {str(p) for p in ports}
                and token.start[0] not in allowed
            ):
                found["ports (8000, 8080)"].append(f"{relative}:{token.start[0]}: {token.line.strip()}")
    return {concept: sorted(set(entries)) for concept, entries in found.items()}


@pytest.mark.parametrize("concept", [*RULES, "ports (8000, 8080)"])
def test_a_default_is_written_once(concept):
    """No module of app/ writes the default again as a literal: it imports the declared constant."""
    again = literal_defaults(ROOT)[concept]
    assert not again, f"the {concept} is written as a literal again (import its constant instead):\n" + "\n".join(again)


def test_the_constants_are_declared_where_the_rules_say():
    """Each constant the rules exempt is assigned in its declaring module (a rule naming nothing proves nothing)."""
    for home, names, *_ in [*RULES.values(), PORTS]:
        text = (ROOT / home).read_text(encoding="utf-8")
        for name in names:
            assert _declaring_lines(text, (name,)), f"{name} is not declared in {home}"


def test_the_patterns_catch_the_literal_defaults_they_are_for(tmp_path):
    """Each pattern finds a literal default of the kind it is for, in a module written for the test."""
    module = tmp_path / "app" / "sample.py"
    module.parent.mkdir()
    module.write_text(
        "def f(mains_hz: float = 50.0, rate_hz: float = 100.0):\n"
        "    return 50.0\n"
        'MAINS = spec(name="mains", default=50.0)\n'
        "TAKE_RATE_HZ = 100.0\n"
        "GUI_TIME_BUDGET_S = 20.0\n"
        "time_budget_s: float = parameter(\n    60.0, 'x')\n"
        "port = 8000\n"
        "RATE_HZ = 1000.0  # not the take rate\n",
        encoding="utf-8",
    )
    found = literal_defaults(tmp_path)
    lines = {concept: sorted(int(entry.split(":")[1]) for entry in entries) for concept, entries in found.items()}
    assert lines == {
        "mains frequency (50 Hz)": [1, 2, 3],
        "take rate (100 Hz)": [1, 4],
        "time budget (20, 30, 60 s)": [5, 7],
        "ports (8000, 8080)": [8],
    }, lines
