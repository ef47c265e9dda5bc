"""Bad and useless command-line input: every refusal names what is valid, every ignored option warns,
and every bounded option's --help shows its range (docs/cli.md)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json

import numpy as np
import pytest
from support import RECORDINGS, demonstration_file

from app.cli import build_parser, main
from app.errors import InvalidParameterError, SignalError
from app.io import semg_csv
from app.parameters import specs
from app.robot import ExportConfig
from app.splines import Demonstration, OptimizationConfig
from app.synthetic import obstacle_course

SEMG = RECORDINGS / "obstacle_course_synthetic_semg.csv"
MVC = RECORDINGS / "mvc_calibration_synthetic_semg.csv"


@pytest.fixture(scope="module")
def small_demo(tmp_path_factory):
    d = obstacle_course(n_samples=150, duration=15.0, seed=3)  # slow: within the Panda's limits
    return demonstration_file(tmp_path_factory.mktemp("demo"), Demonstration(d.t, d.position, stiffness=d.stiffness))


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cal") / "cal.json"
    assert main(["calibrate", str(MVC), "--out", str(path)]) == 0
    return path


def _refused(argv, capsys) -> str:
    """The one stderr line of a command the parser refuses (exit status 2)."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _warnings(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]


# ---------------------------------------------------------------------------------------- 1: rates


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("nan", "rate must be a finite number in (0, 2000] Hz, got nan"),
        ("inf", "rate must be a finite number in (0, 2000] Hz, got inf"),
        ("1e6", "rate must be in (0, 2000] Hz, got 1e+06 Hz"),
        ("0", "rate must be in (0, 2000] Hz, got 0 Hz"),
        ("abc", "rate must be a number in (0, 2000] Hz, got 'abc'"),
    ],
)
@pytest.mark.parametrize("command", ["optimize", "stiffness"])
def test_a_bad_rate_is_refused_by_the_parser_with_the_valid_range(command, value, message, small_demo, capsys):
    """--rate nan (inf, too high, 0, text) is refused before any work, saying a finite number in (0, 2000] Hz."""
    argv = {
        "optimize": ["optimize", str(small_demo), "--out", "never.csv"],
        "stiffness": ["stiffness", str(SEMG), "--calibration", "never.json", "--out", "never.csv"],
    }[command]
    line = _refused([*argv, "--rate", value], capsys)
    assert line == f"error: python -m app {command}: argument --rate: {message} (see --help)"


# ------------------------------------------------------------------------------- 3: ignored options


def test_speed_without_the_constant_speed_law_warns_and_the_export_is_unchanged(small_demo, tmp_path, capsys):
    """--speed under the demonstration's time law: one warning line saying why and how; the CSV is the
    same as without --speed."""
    with_speed, without = tmp_path / "with.csv", tmp_path / "without.csv"
    assert main(["optimize", str(small_demo), "--no-joints", "--out", str(with_speed), "--speed", "0.2"]) == 0
    assert _warnings(capsys) == [
        "warning: --speed 0.2 has no effect: it is the tool speed of the constant-speed time law, and the time law "
        "is demonstration; add --time-law constant-speed to move at that speed"
    ]
    assert main(["optimize", str(small_demo), "--no-joints", "--out", str(without)]) == 0
    assert _warnings(capsys) == []
    assert with_speed.read_text() == without.read_text()


def test_speed_warns_only_when_it_has_no_effect(capsys):
    """No warning under constant-speed; under another law, or without an export, one line each."""
    from app.cli.optimize import _warn_unused_export_options

    args = argparse.Namespace(
        out="t.csv", report=None, rate=None, time_law=None, speed=0.2, no_joints=False, place=None
    )
    _warn_unused_export_options(args, ExportConfig(time_law="constant-speed", speed=0.2))
    assert _warnings(capsys) == []
    _warn_unused_export_options(args, ExportConfig(time_law="scaled", speed=0.2))
    assert _warnings(capsys) == [
        "warning: --speed 0.2 has no effect: it is the tool speed of the constant-speed time law, and the time law "
        "is scaled; add --time-law constant-speed to move at that speed"
    ]
    args.out, args.rate, args.place = None, 100.0, "0,0,0.1"
    _warn_unused_export_options(args, ExportConfig(time_law="constant-speed", speed=0.2))
    assert _warnings(capsys) == [
        "warning: --rate, --speed, --place have no effect: nothing is exported; add --out TRAJ.csv (or --report "
        "REPORT.json) to export the trajectory"
    ]


def test_optimize_warns_of_semg_and_stiffness_options_that_do_not_apply(small_demo, capsys):
    """--semg-alignment without --semg, --uniform-stiffness with a stiffness column: one line each."""
    argv = ["optimize", str(small_demo), "--semg-alignment", "causal", "--uniform-stiffness", "0.5"]
    assert main(argv) == 0
    assert _warnings(capsys) == [
        "warning: --semg-alignment has no effect: there is no sEMG recording (--semg) to take the stiffness from; "
        "add --semg SEMG.csv --calibration CAL.json to use one",
        "warning: --uniform-stiffness has no effect: the stiffness comes from the stiffness column; it applies to a "
        "plain t,x,y,z demonstration",
    ]


def test_stiffness_of_a_file_with_duration_warns_and_uses_the_whole_recording(calibration_file, tmp_path, capsys):
    """stiffness FILE --duration 1: the duration is for --stream; the output covers the whole file either way."""
    short = tmp_path / "short.csv"
    semg = np.loadtxt(SEMG, delimiter=",", skiprows=1)[:3000]
    short.write_text(semg_csv(semg[:, 0], semg[:, 1:]))
    out_with, out_without = tmp_path / "with.csv", tmp_path / "without.csv"
    base = ["stiffness", str(short), "--calibration", str(calibration_file)]
    assert main([*base, "--out", str(out_with), "--duration", "1"]) == 0
    assert _warnings(capsys) == [
        f"warning: --duration 1 has no effect: it says how long to record a live --stream, and the recording {short} "
        "is used whole; give --stream SELECTOR instead of SEMG.csv to use a live stream"
    ]
    assert main([*base, "--out", str(out_without)]) == 0
    assert _warnings(capsys) == []
    assert out_with.read_text() == out_without.read_text()
    assert len(out_with.read_text().splitlines()) == 3001  # 3 s at 1 kHz, not 1 s


def test_semg_rate_of_a_file_with_times_and_lsl_scope_of_a_file_warn(tmp_path, capsys):
    """calibrate FILE --semg-rate 2000 --lsl-scope link: the t column gives the rate, no stream is looked for;
    the calibration is the one without them."""
    plain, odd = tmp_path / "plain.json", tmp_path / "odd.json"
    assert main(["calibrate", str(MVC), "--out", str(plain)]) == 0
    capsys.readouterr()
    assert main(["calibrate", str(MVC), "--out", str(odd), "--semg-rate", "2000", "--lsl-scope", "link"]) == 0
    assert _warnings(capsys) == [
        "warning: --lsl-scope link has no effect: it says where to look for a live --stream, and none is used; "
        "give --stream SELECTOR instead of SEMG.csv to use a live stream",
        f"warning: --semg-rate 2000 has no effect: {MVC} has a t column, whose times give its rate (1000 Hz); it "
        "applies to a file without a t column",
    ]
    assert json.loads(odd.read_text()) == json.loads(plain.read_text())


def test_file_options_with_a_stream_warn(capsys):
    """--semg-rate and --semg-alignment with --stream: the stream's rate is used, a live window is causal."""
    from app.cli._live import _warn_unused_source_options

    args = argparse.Namespace(semg_rate=2000.0, semg_alignment="centred", duration=2.0, lsl_scope=None)
    _warn_unused_source_options(args, "stream")
    assert _warnings(capsys) == [
        "warning: --semg-rate 2000 has no effect: a live stream's samples come at the stream's own rate; it applies "
        "to a recording (SEMG.csv instead of --stream)",
        "warning: --semg-alignment centred has no effect: a live stream's RMS window always ends at the newest "
        "sample (causal); it applies to a recording (SEMG.csv instead of --stream)",
    ]
    _warn_unused_source_options(argparse.Namespace(semg_rate=None, semg_alignment=None, lsl_scope="link"), "stream")
    assert _warnings(capsys) == []


# ----------------------------------------------------------------------------------- 4: semg-stream


def _semg_file(tmp_path, rate_hz: float, n: int = 50):
    path = tmp_path / f"semg_{rate_hz:g}.csv"
    path.write_text(semg_csv(np.arange(n) / rate_hz, np.random.default_rng(0).normal(size=(n, 2))))
    return path


@pytest.fixture()
def no_sigterm_handler(monkeypatch):
    monkeypatch.setattr("app.cli.semg_stream.signal.signal", lambda *args: None)  # pytest keeps its own


@pytest.mark.usefixtures("no_sigterm_handler")
@pytest.mark.parametrize("rate", [None, "1000"])
def test_semg_stream_refuses_a_file_below_500_hz(tmp_path, capsys, rate):
    """A 100 Hz file is refused (with or without --rate): no live inlet would take it."""
    path = _semg_file(tmp_path, 100.0)
    argv = ["semg-stream", str(path)] + (["--rate", rate] if rate else [])
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.strip() == (
        f"error: {path} is sampled at 100 Hz, below the 500 Hz the sEMG chain needs (a live stream below 500 Hz is "
        "refused); stream a recording made at >= 500 Hz (1000 Hz is usual)"
    )
    assert "streaming" not in captured.out


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("1e9", "rate must be in [500, 20000] Hz, got 1e+09 Hz"),
        ("400", "rate must be in [500, 20000] Hz, got 400 Hz"),
        ("nan", "rate must be a finite number in [500, 20000] Hz, got nan"),
    ],
)
def test_semg_stream_rate_is_bounded(tmp_path, capsys, value, message):
    """--rate outside [500, 20000] Hz is refused by the parser, naming the range."""
    line = _refused(["semg-stream", str(_semg_file(tmp_path, 1000.0)), "--rate", value], capsys)
    assert line == f"error: python -m app semg-stream: argument --rate: {message} (see --help)"


def test_stream_rate_check_of_the_library():
    """check_stream_rate: the file's own rate must be >= 500 Hz; the asked rate, or the file's, <= 20 kHz."""
    from app.lsl import check_stream_rate

    assert check_stream_rate(1000.0) == 1000.0 and check_stream_rate(1000.0, 2000.0) == 2000.0
    with pytest.raises(SignalError, match="sampled at 499 Hz, below the 500 Hz"):
        check_stream_rate(499.0, 1000.0)
    with pytest.raises(SignalError, match=r"sampled at 50000 Hz, above the 20000 Hz .* in \[500, 20000\] Hz"):
        check_stream_rate(50_000.0)
    assert check_stream_rate(50_000.0, 20_000.0) == 20_000.0
    with pytest.raises(InvalidParameterError, match=r"rate must be in \[500, 20000\] Hz, got 20001 Hz"):
        check_stream_rate(1000.0, 20_001.0)


# ------------------------------------------------------------------------------------ 5: --help ranges


def _parsers():
    from app.cli.serve import build_parser as server_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {**{name: p for name, p in sub.choices.items() if name != "serve"}, "serve": server_parser()}


def _options():
    for command, parser in _parsers().items():
        for action in parser._actions:
            if action.option_strings and action.type is not None and action.choices is None:  # argparse lists choices
                yield pytest.param(command, parser, action, id=f"{command} {action.option_strings[0]}")


@pytest.mark.parametrize(("command", "parser", "action"), list(_options()))
def test_every_bounded_option_shows_its_range_in_help(command, parser, action):
    """Every option with a value type is a declared parameter, and `--help` shows its valid range."""
    spec = getattr(action.type, "spec", None)
    assert spec is not None, f"{command} {action.option_strings[0]} has a type but no declared range"
    assert spec.range_text(), spec
    shown = " ".join(parser.format_help().split())
    assert f"{action.option_strings[0]} {action.metavar}" in shown
    assert spec.range_text() in " ".join(action.help.split())
    assert " ".join(action.help.split()) in shown


def test_every_declared_parameter_of_optimize_shows_its_range():
    """The declared bounds of OptimizationConfig and ExportConfig are all in `optimize --help`."""
    parser = _parsers()["optimize"]
    shown = " ".join(parser.format_help().split())
    for spec in specs(OptimizationConfig) + specs(ExportConfig):
        action = next(a for a in parser._actions if spec.flag in a.option_strings)
        if spec.choices:  # the metavar lists them: --constraint box|ball|cylinder
            assert action.metavar == "|".join(spec.choices) and f"{spec.flag} {action.metavar}" in shown
        else:
            assert spec.range_text() in action.help and " ".join(action.help.split()) in shown, spec.flag


def test_help_of_the_rate_options_names_the_range(capsys):
    """What a user reads: `optimize --help` says the export rate is in (0, 2000] Hz, semg-stream's [500, 20000]."""
    for command, text in (("optimize", "in (0, 2000] Hz"), ("semg-stream", "in [500, 20000] Hz")):
        with contextlib.redirect_stdout(io.StringIO()) as out, pytest.raises(SystemExit):
            main([command, "--help"])
        options = out.getvalue().split("options:", 1)[1]
        rate_help = " ".join(options.split("--rate HZ", 1)[1].split("\n  -", 1)[0].split())
        assert text in rate_help
