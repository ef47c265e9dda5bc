"""Paper 001's tables, ours next to the paper's, each with a note on how ours differ."""

from __future__ import annotations

from app.reproduce.rows import Table

__all__ = ["tables_001"]


def _table1(m: dict) -> dict:
    t = Table(
        m,
        "p001-table1",
        "Paper 001, Table I and Fig. 6: target following (ours: simulated users; DSJ with our T and L)",
        "001 Table I",
    )
    for law in ("gn", "lqt", "vm", "gc"):
        run, row = f"p001.target_following.{law}", law.upper()
        tremor = f"{run}.with_tremor"
        t.add(row, "||e|| mean", "cm", "cm", [f"{tremor}.mean_error_m"], [f"p001.table1.{law}.mean_error_cm"])
        t.add(row, "||e|| std", "cm", "cm", [f"{tremor}.std_error_m"], [f"p001.table1.{law}.std_error_cm"])
        kinds = (("phase", "s"), ("position", "x")) if law != "gc" else (("position", "x"),)
        for kind, symbol in kinds:
            t.add(
                row,
                f"DSJ({symbol}), eq. (21) as printed (2nd derivative)",
                "",
                "value",
                [f"{tremor}.dsj_{kind}_printed"],
                [f"p001.table1.{law}.dsj_{kind}"],
            )
            t.add(row, f"DSJ({symbol}) of the jerk, printed sum", "", "value", [f"{tremor}.dsj_{kind}"])
            t.add(
                row,
                f"DSJ({symbol}) of the jerk, rate-independent",
                "",
                "value",
                [f"{tremor}.dsj_{kind}_rate_independent"],
            )
        t.add(row, "DSJ(x) as printed, without tremor", "", "value", [f"{run}.without_tremor.dsj_position_printed"])
        t.add(row, "||F|| mean (Fig. 6(c))", "N", "value", [f"{tremor}.force_mean"])
        t.add(row, f"||F|| mean after the first {m['p001']['settings']['startup_s']:g} s", "N", "value",
              [f"{run}.force_mean_after_startup"])  # fmt: skip
        t.add(row, "||F|| - |F_tau| mean (Fig. 6(d))", "N", "value", [f"{tremor}.force_off_tangent_mean"])
        t.add(row, "phase update, median", "ms", "ms", [f"{tremor}.step_seconds_median"])
        t.add(row, "phase update, 99th percentile", "ms", "ms", [f"{tremor}.step_seconds_p99"])
    return t.table


def _vibration(m: dict) -> dict:
    t = Table(
        m, "p001-vibration", "Paper 001, Sec. IV-C: phase acceleration by curvature, target following", "001 Sec. IV-C"
    )
    for law in ("gn", "lqt", "vm"):
        for condition in ("with_tremor", "without_tremor"):
            path = f"p001.target_following.{law}.vibration_{condition}"
            label = condition.replace("_", " ")
            t.add(law.upper(), f"RMS s_ddot, most curved quarter, {label}", "m/s^2", "value",
                  [f"{path}.s_ddot_rms_high_curvature"])  # fmt: skip
            t.add(law.upper(), f"RMS s_ddot, least curved quarter, {label}", "m/s^2", "value",
                  [f"{path}.s_ddot_rms_low_curvature"])  # fmt: skip
    return t.table


def _fig5(m: dict) -> dict:
    t = Table(m, "p001-fig5", "Paper 001, Fig. 5: center reaching, force near the EDS", "001 Fig. 5")
    for law in ("gn", "lqt", "vm"):
        for key, column, unit, op in (
            ("mean_error_m", "mean ||x - goal|| (Fig. 5(b))", "cm", "cm"),
            ("pooled_force_rate_median_near_eds", "d|F|/dt near the EDS, median", "N/s", "value"),
            ("pooled_force_angle_rate_median_near_eds", "d angle(F)/dt near the EDS, median", "rad/s", "value"),
            ("pooled_force_angle_rate_p95_near_eds", "d angle(F)/dt near the EDS, 95th percentile", "rad/s", "value"),
            ("max_phase_rate", "max |s_dot|", "m/s", "value"),
            ("dsj_phase_printed", "DSJ(s), as printed", "", "value"),
            ("dsj_position_printed", "DSJ(x), as printed", "", "value"),
            ("near_eds_fraction", "share of time near the EDS", "", "value"),
        ):
            t.add(law.upper(), column, unit, op, [f"p001.center_reaching.{law}.{key}"])
    return t.table


def _fig3(m: dict) -> dict:
    t = Table(m, "p001-fig3", "Paper 001, Fig. 3: LQT toward a still target, by c2", "001 Fig. 3")
    for k, entry in enumerate(m["p001"]["fig3"]):
        path, row = f"p001.fig3.{k}", f"c2 = {entry['c2_requested']:g}"
        t.add(row, "T_W", "steps", "value", [f"{path}.window"])
        t.add(row, "c2 used", "", "value", [f"{path}.c2"])
        t.add(row, "settle within 1 mm", "s", "value", [f"{path}.settle_time_s"])
        t.add(row, "min(s_dot) / peak", "", "value", [f"{path}.velocity_min_over_peak"])
    return t.table


def _convexity(m: dict) -> dict:
    t = Table(
        m, "p001-convexity", "Paper 001, Fig. 2 and eq. (8)-(9): the cost's curvature along the normal", "001 Fig. 2"
    )
    for k, entry in enumerate(m["p001"]["convexity"]["points"]):
        path, key = f"p001.convexity.points.{k}", f"{entry['deviation_over_radius']:g}"
        t.add(
            f"deviation = {key} r", "c''(s_bar), central differences", "", "value", [f"{path}.cost_second_derivative"]
        )
        t.add(f"deviation = {key} r", "2 x margin of eq. (8)", "", "value", [f"{path}.eq8_margin_times_2"])
    return t.table


def _settings(m: dict) -> dict:
    t = Table(m, "p001-settings", "Paper 001: LQT weights used", "001 Sec. IV")
    for scenario, key in (("center reaching", "center_reaching"), ("target following", "target_following")):
        for weight in ("c1", "c2"):
            path = f"p001.settings.{key}.{weight}"
            t.add(scenario, f"LQT {weight}", "", "value", [path], [path])
        t.add(scenario, "T_W", "steps", "value", [f"p001.settings.{key}.window"])
    return t.table


def _notes(m: dict) -> dict[str, str]:
    settings = m["p001"]["settings"]
    convexity = m["p001"]["convexity"]
    return {
        "p001-table1": "Our T and L are "
        f"{settings['target_duration_s']:g} s and {settings['target_path_length_m']:.2f} m against the paper's 50 s "
        "and 3.5 m, and the paper's DSJ sums samples at its own rate, so compare ratios between laws. Eq. (21) prints "
        "the second derivative (DSJ(s) sums s_ddot^2, DSJ(x) sums ||x_ddot||^2); the verdicts read that form, and the "
        "jerk form is given beside it. Our errors are smaller because the simulated user's only imprecisions are a "
        f"{settings['reaction_s']:g} s reaction delay and tremor. Phase-update times are wall-clock in this run.",
        "p001-vibration": "s_ddot by differences of s_dot for every law alike, after the first "
        f"{settings['startup_s']:g} s; quarters by the curvature at s_t.",
        "p001-fig5": "The paper gives this figure as box plots without numbers; ours pools every simulated user's "
        "samples near the EDS (margin of eq. (8) below 0.2).",
        "p001-fig3": "The still-target scenario: the hand holds still ahead of the phase; LQT with c1 = 400, c3 = "
        "0.01, R = 1e-5 and the c2 of the row.",
        "p001-convexity": "At the most curved point of the target-following curve (r = "
        f"{100 * convexity['radius_m']:.1f}"
        f" cm); h = {1000 * convexity['step_m']:g} mm.",
        "p001-settings": "As in the paper.",
    }


def tables_001(measured: dict) -> list[dict]:
    """Paper 001's tables, each with its note."""
    tables = [
        _table1(measured),
        _vibration(measured),
        _fig5(measured),
        _fig3(measured),
        _convexity(measured),
        _settings(measured),
    ]
    notes = _notes(measured)
    for table in tables:
        table["note"] = notes[table["id"]]
    return tables
