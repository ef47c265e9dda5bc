"""Ours next to the paper's: table rows recomputable from results.json, and the claims' verdicts.

A row names the measured numbers (dotted paths into ``results["measured"]``) and the paper's
numbers (keys of ``results["paper"]``) it is made of, and the operation that combines them; the
same operation gives both columns, so a reader (or a test) can recompute every row from the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from app.reproduce.paper import paper_values

__all__ = ["OPERATIONS", "build_claims", "build_tables", "evaluate", "percent_change", "resolve"]


def percent_change(before: float, after: float) -> float:
    """The change from ``before`` to ``after`` in percent of ``before``: every "change" the report gives."""
    return 100.0 * (after - before) / before


OPERATIONS: dict[str, Callable[..., float]] = {
    "value": lambda a: a,
    "cm": lambda a: 100.0 * a,  # [m] -> [cm]
    "percent_change": percent_change,
    "ratio": lambda a, b: a / b,
    "log10_ratio": lambda a, b: math.log10(a / b),
}


def resolve(tree: dict, path: str):
    """The value at a dotted path ("p000.table1.original.pav_torque.3") of nested dicts and lists."""
    node = tree
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def evaluate(op: str, values: list) -> float | None:
    """Apply a row's operation; None if a value is missing."""
    if any(v is None for v in values):
        return None
    return float(OPERATIONS[op](*values))


class _Table:
    """Rows of one table, each built from named measured numbers and the paper's values."""

    def __init__(self, measured: dict, table_id: str, title: str, source: str) -> None:
        self.measured, self.paper = measured, paper_values()
        self.table = {"id": table_id, "title": title, "rows": []}
        self.source = source

    def add(self, row: str, column: str, unit: str, op: str, ours, theirs=(), note: str = "") -> None:
        ours_value = evaluate(op, [resolve(self.measured, path) for path in ours])
        paper_value = evaluate(op, [self.paper[key].value for key in theirs]) if theirs else None
        self.table["rows"].append(
            {
                "table": self.source,
                "row": row,
                "column": column,
                "unit": unit,
                "op": op,
                "ours_from": list(ours),
                "paper_from": list(theirs),
                "ours": ours_value,
                "paper": paper_value,
                "note": note,
            }
        )


TABLE3_ROWS = (
    ("approximated", "approximated (lambda = 0)"),
    ("smoothing", "smoothing (lambda = 1e-5)"),
    ("constrained_rho", "constrained, rho = rho*"),
    ("constrained_half_rho", "constrained, rho = rho*/2"),
    ("constrained_double_rho", "constrained, rho = 2 rho*"),
)


def _table1_000(m: dict) -> dict:
    t = _Table(
        m,
        "p000-table1",
        "Paper 000, Table I: peak absolute joint tracking error and torque, executing "
        "the demonstrated and the optimized trajectory on the simulated Panda",
        "000 Table I",
    )
    for quantity, label, unit in (
        ("pav_tracking_error", "PAV tracking error", "rad"),
        ("pav_torque", "PAV torque", "N m"),
    ):
        for i in range(7):
            a, b = f"p000.table1.original.{quantity}.{i}", f"p000.table1.optimized.{quantity}.{i}"
            t.add(f"joint {i + 1}", f"{label}, original", unit, "value", [a], [a])
            t.add(f"joint {i + 1}", f"{label}, optimized", unit, "value", [b], [b])
            t.add(f"joint {i + 1}", f"{label}, change", "%", "percent_change", [a, b], [a, b])
    return t.table


def _table2_000(m: dict) -> dict:
    t = _Table(m, "p000-table2", "Paper 000, Table II: norm of velocity and acceleration", "000 Table II")
    for name, label, unit in (
        ("peak_speed", "speed, peak", "m/s"),
        ("mean_speed", "speed, mean", "m/s"),
        ("peak_acceleration", "acceleration, peak", "m/s^2"),
        ("mean_acceleration", "acceleration, mean", "m/s^2"),
    ):
        a, b = f"p000.table2.original.{name}", f"p000.table2.optimized.{name}"
        t.add(label, "original", unit, "value", [a], [a], "the paper gives no unit; compare the change")
        t.add(label, "optimized", unit, "value", [b], [b])
        t.add(label, "change", "%", "percent_change", [a, b], [a, b])
    return t.table


def _table3_000(m: dict, key: str, title: str) -> dict:
    t = _Table(m, f"p000-{key.replace('_', '-')}", title, "000 Table III")
    for name, label in TABLE3_ROWS:
        t.add(label, "J1", "m^2", "value", [f"p000.{key}.{name}.J1"], [f"p000.table3.{name}.J1"])
        t.add(label, "J2", "m^2", "value", [f"p000.{key}.{name}.J2"], [f"p000.table3.{name}.J2"])
        t.add(label, "N + 1", "", "value", [f"p000.{key}.{name}.n_control_points"])
    return t.table


def _jerk_000(m: dict) -> dict:
    t = _Table(m, "p000-jerk", "Paper 000, Sec. VI-D: jerk MAV and MHAV by requested stiffness level", "000 Sec. VI-D")
    for level in ("minimum", "intermediate", "highest", "all"):
        for stat in ("mav", "mhav"):
            for which in ("demonstration", "optimized"):
                label = "demonstrated" if which == "demonstration" else "optimized"
                t.add(
                    f"{level} stiffness",
                    f"jerk {stat.upper()}, {label}",
                    "m/s^3",
                    "value",
                    [f"p000.jerk.{level}.{which}.{stat}"],
                )
        t.add(
            f"{level} stiffness",
            "MAV reduction",
            "orders of magnitude",
            "log10_ratio",
            [f"p000.jerk.{level}.demonstration.mav", f"p000.jerk.{level}.optimized.mav"],
            note="paper: five to six orders",
        )
    return t.table


def _control_points_000(m: dict) -> dict:
    t = _Table(m, "p000-control-points", "Paper 000, Alg. 1: control points N + 1 against the tolerance", "000 Alg. 1")
    for k, scale in enumerate(m["p000"]["control_points"]["rho_scale"]):
        t.add(f"rho = {scale:g} rho*", "N + 1", "", "value", [f"p000.control_points.n_control_points.{k}"])
    return t.table


def _table1_001(m: dict) -> dict:
    t = _Table(
        m,
        "p001-table1",
        "Paper 001, Table I and Fig. 6: target following (ours: simulated users; DSJ with our T and L)",
        "001 Table I",
    )
    for law in ("gn", "lqt", "vm", "gc"):
        run, row = f"p001.target_following.{law}", law.upper()
        t.add(row, "||e|| mean", "cm", "cm", [f"{run}.with_tremor.mean_error_m"], [f"p001.table1.{law}.mean_error_cm"])
        t.add(row, "||e|| std", "cm", "cm", [f"{run}.with_tremor.std_error_m"], [f"p001.table1.{law}.std_error_cm"])
        if law != "gc":
            t.add(
                row,
                "DSJ(s), paper's form",
                "",
                "value",
                [f"{run}.with_tremor.dsj_phase"],
                [f"p001.table1.{law}.dsj_phase"],
            )
            t.add(row, "DSJ(s), rate-independent", "", "value", [f"{run}.with_tremor.dsj_phase_rate_independent"])
        t.add(
            row,
            "DSJ(x), paper's form",
            "",
            "value",
            [f"{run}.with_tremor.dsj_position"],
            [f"p001.table1.{law}.dsj_position"],
        )
        t.add(row, "DSJ(x), rate-independent", "", "value", [f"{run}.with_tremor.dsj_position_rate_independent"])
        t.add(row, "DSJ(x) without tremor, paper's form", "", "value", [f"{run}.without_tremor.dsj_position"])
        t.add(
            row,
            "DSJ(x) without tremor, rate-independent",
            "",
            "value",
            [f"{run}.without_tremor.dsj_position_rate_independent"],
        )
        t.add(row, "||F|| mean (Fig. 6(c))", "N", "value", [f"{run}.with_tremor.force_mean"])
        t.add(row, "||F|| - |F_tau| mean (Fig. 6(d))", "N", "value", [f"{run}.with_tremor.force_off_tangent_mean"])
    return t.table


def _fig5_001(m: dict) -> dict:
    t = _Table(m, "p001-fig5", "Paper 001, Fig. 5: center reaching, force near the EDS", "001 Fig. 5")
    for law in ("gn", "lqt", "vm"):
        for key, column, unit in (
            ("pooled_force_rate_median_near_eds", "d|F|/dt near the EDS, median", "N/s"),
            ("pooled_force_angle_rate_median_near_eds", "d angle(F)/dt near the EDS, median", "rad/s"),
            ("pooled_force_angle_rate_p95_near_eds", "d angle(F)/dt near the EDS, 95th percentile", "rad/s"),
            ("max_phase_rate", "max |s_dot|", "m/s"),
            ("dsj_phase", "DSJ(s), paper's form", ""),
            ("dsj_position", "DSJ(x), paper's form", ""),
            ("near_eds_fraction", "share of time near the EDS", ""),
        ):
            t.add(law.upper(), column, unit, "value", [f"p001.center_reaching.{law}.{key}"])
    return t.table


def _settings_001(m: dict) -> dict:
    t = _Table(m, "p001-settings", "Paper 001: LQT weights used", "001 Sec. IV")
    for scenario, key in (("center reaching", "center_reaching"), ("target following", "target_following")):
        for weight in ("c1", "c2"):
            path = f"p001.settings.{key}.{weight}"
            t.add(scenario, f"LQT {weight}", "", "value", [path], [path])
    return t.table


def _median_ratio(ours: list, theirs: list) -> float:
    ratios = sorted(a / b for a, b in zip(ours, theirs, strict=True))
    return ratios[len(ratios) // 2]


def _notes(m: dict) -> dict[str, str]:
    """One sentence per table: where ours and the paper's differ, and why."""
    paper = paper_values()
    t1 = m["p000"]["table1"]
    error_ratio = _median_ratio(
        t1["original"]["pav_tracking_error"],
        [paper[f"p000.table1.original.pav_tracking_error.{i}"].value for i in range(7)],
    )
    t3 = m["p000"]["table3_one_n"]
    j2_ratio = paper["p000.table3.approximated.J2"].value / t3["approximated"]["J2"]
    settings = m["p001"]["settings"]
    rate = m["p000"]["rate_hz"]
    return {
        "p000-table1": f"Our peak errors are {error_ratio:.2g} times the paper's (median over joints): the simulated "
        "Panda has an exact model, no friction, no sensor noise and no delay, and executes a synthetic "
        "demonstration of another path; compare the changes.",
        "p000-table2": "The paper prints no unit; ours are m/s and m/s^2 on a slower synthetic demonstration sampled "
        f"at {rate:.0f} Hz, so only the changes compare.",
        "p000-table3": "With Alg. 1's N + 1 per row each spline has its own basis, and at rho* and 2 rho* the "
        "smoothing spline already lies inside the tube, so the constrained rows equal it.",
        "p000-table3-one-n": f"The paper's J2 is {j2_ratio:.2g} times ours for the approximating spline: its path "
        "has more and sharper corners per unit of u; on one basis only lambda and rho differ between the rows.",
        "p000-jerk": "The paper reports box plots over ten subjects; ours is one synthetic demonstration, "
        f"its jerk by finite differences at {rate:.0f} Hz.",
        "p000-control-points": "The paper gives no such sweep; it states that looser tubes need fewer control "
        "points, which the counts check.",
        "p001-table1": "Our T and L are "
        f"{settings['target_duration_s']:g} s and {settings['target_path_length_m']:.2f} m against the paper's 50 s "
        "and 3.5 m, and the paper's DSJ sums samples at its own rate, so compare ratios between laws; our errors are "
        f"smaller because the simulated user's only imprecisions are a {settings['reaction_s']:g} s reaction delay "
        "and tremor.",
        "p001-fig5": "The paper gives this figure as box plots without numbers; ours pools every simulated user's "
        "samples near the EDS.",
        "p001-settings": "As in the paper.",
    }


def build_tables(measured: dict) -> list[dict]:
    """Every ours-vs-paper table of the report, each with its note on how ours differ."""
    tables = _tables(measured)
    notes = _notes(measured)
    for table in tables:
        table["note"] = notes[table["id"]]
    return tables


def _tables(measured: dict) -> list[dict]:
    return [
        _table1_000(measured),
        _table2_000(measured),
        _table3_000(
            measured,
            "table3",
            "Paper 000, Table III: J1 and J2, each spline with the N + 1 that Alg. 1 finds for its tolerance",
        ),
        _table3_000(
            measured,
            "table3_one_n",
            "Paper 000, Table III on one basis: every spline with the N + 1 that Alg. 1 needs for rho*/2",
        ),
        _jerk_000(measured),
        _control_points_000(measured),
        _table1_001(measured),
        _fig5_001(measured),
        _settings_001(measured),
    ]


def _claim(paper, claim, check, reproduced, evidence, why_not, why_yes="", partly=False):
    verdict = "partly" if partly else ("reproduced" if reproduced else "not reproduced")
    return {
        "paper": paper,
        "claim": claim,
        "check": check,
        "verdict": verdict,
        "evidence": evidence,
        "explanation": why_yes if reproduced and not partly else why_not,
    }


def build_claims(measured: dict) -> list[dict]:
    """Each qualitative claim a simulation can test, with its verdict and one sentence of why."""
    p0, p1 = measured["p000"], measured["p001"]
    claims = []

    t2 = p0["table2"]
    changes = {
        k: percent_change(t2["original"][k], t2["optimized"][k])
        for k in ("peak_speed", "peak_acceleration", "mean_speed")
    }
    claims.append(
        _claim(
            "000",
            "The optimized trajectory has lower peak speed and acceleration (Table II: -63.20 %, -92.98 %).",
            "peak speed and peak acceleration change < 0",
            changes["peak_speed"] < 0 and changes["peak_acceleration"] < 0,
            f"peak speed {changes['peak_speed']:+.1f} %, peak acceleration {changes['peak_acceleration']:+.1f} %, "
            f"mean speed {changes['mean_speed']:+.1f} %",
            "The optimized spline does not lower the peaks on this demonstration.",
            f"The acceleration drops more than in the paper because our demonstration is sampled at "
            f"{p0['rate_hz']:.0f} Hz with tremor, which finite differences turn into large accelerations.",
        )
    )

    one = p0["table3_one_n"]
    order = ["approximated", "constrained_half_rho", "constrained_rho", "constrained_double_rho", "smoothing"]
    j2 = [one[k]["J2"] for k in order]
    j2_ordered = all(a >= b * (1 - 1e-9) for a, b in zip(j2, j2[1:], strict=False))
    alg = p0["table3"]
    j2_alg = [alg[k]["J2"] for k in order]
    claims.append(
        _claim(
            "000",
            "J2 falls from the approximating spline through the constrained ones (rho*/2, rho*, 2 rho*) to "
            "the smoothing spline (Table III).",
            "on one basis: J2(lambda = 0) >= J2(rho*/2) >= J2(rho*) >= J2(2 rho*) >= J2(smoothing)",
            j2_ordered,
            "J2 on one basis: "
            + ", ".join(f"{v:.4g}" for v in j2)
            + "; with Alg. 1's N + 1 per row: "
            + ", ".join(f"{v:.4g}" for v in j2_alg),
            "On one basis the ordering breaks; with Alg. 1's N + 1 per row it cannot hold, since each row has "
            "its own basis.",
            "With Alg. 1's own N + 1 per row (first Table III) the rows are not comparable, because rho*/2 "
            f"needs {alg['constrained_half_rho']['n_control_points']} control points against "
            f"{alg['constrained_rho']['n_control_points']} for rho*; and at rho* and 2 rho* the smoothing spline is "
            "already inside the tube on our smoother synthetic demonstration, so those rows equal it.",
        )
    )
    j1 = [one[k]["J1"] for k in order]
    j1_ordered = all(a <= b * (1 + 1e-9) for a, b in zip(j1, j1[1:], strict=False))
    claims.append(
        _claim(
            "000",
            "J1 grows as the tube widens, from the approximating to the smoothing spline (Table III).",
            "on one basis: J1(lambda = 0) <= J1(rho*/2) <= J1(rho*) <= J1(2 rho*) <= J1(smoothing)",
            j1_ordered,
            "J1 on one basis: " + ", ".join(f"{v:.4g}" for v in j1),
            "J1 is the error that the constrained problem trades for J2, not what it minimizes: a tighter tube "
            "forces the spline through the jerks of the high-accuracy zones and can raise J1 elsewhere, so only "
            "the approximating and smoothing ends of the ordering are guaranteed.",
            partly=(not j1_ordered) and j1[0] <= min(j1) and j1[-1] >= j1[0],
        )
    )

    n_cp = p0["control_points"]["n_control_points"]
    claims.append(
        _claim(
            "000",
            "Looser tolerances need fewer control points (Alg. 1).",
            "N + 1 never increases as rho grows",
            all(a >= b for a, b in zip(n_cp, n_cp[1:], strict=False)),
            "N + 1 = "
            + ", ".join(str(v) for v in n_cp)
            + " for rho scaled by "
            + ", ".join(f"{s:g}" for s in p0["control_points"]["rho_scale"]),
            "Feasibility is not monotone in N (a larger basis moves the knots), so Alg. 1's first feasible N can "
            "rise with a looser tube.",
        )
    )

    sweep = p0["j1_against_n"]
    j1_values = [v for v in sweep["J1"] if v is not None]
    claims.append(
        _claim(
            "000",
            "J1 falls as N + 1 grows, but not monotonically: fixed knot spacing moves the knots with N (Fig. 5).",
            "J1 at the largest N + 1 below a tenth of J1 at the smallest, with at least one rise between",
            j1_values[-1] < 0.1 * j1_values[0] and sweep["rises"] > 0,
            f"J1 {j1_values[0]:.3g} at N + 1 = {sweep['n_control_points'][0]}, {j1_values[-1]:.3g} at "
            f"N + 1 = {sweep['n_control_points'][-1]}; {sweep['rises']} rises",
            "J1 does not fall with N + 1 as in the paper, or falls monotonically on this demonstration.",
        )
    )

    t1 = p0["table1"]
    worse = [
        f"{name} joint {i + 1}"
        for key, name in (("pav_tracking_error", "error"), ("pav_torque", "torque"))
        for i, (a, b) in enumerate(zip(t1["original"][key], t1["optimized"][key], strict=True))
        if b >= a
    ]
    err_change, tau_change = (
        [percent_change(a, b) for a, b in zip(t1["original"][key], t1["optimized"][key], strict=True)]
        for key in ("pav_tracking_error", "pav_torque")
    )
    claims.append(
        _claim(
            "000",
            "The optimized trajectory lowers the peak tracking error and torque on every joint (Table I: "
            "errors -57 % to -86 %, torques -8 % to -72 %).",
            "all 14 changes < 0",
            not worse,
            f"errors {min(err_change):+.0f} % to {max(err_change):+.0f} %, torques {min(tau_change):+.0f} % to "
            f"{max(tau_change):+.0f} %" + (f"; not lower: {', '.join(worse)}" if worse else ""),
            "Our simulated controller leaves " + ", ".join(worse) + " no lower, because the peak there is set by "
            "gravity or by the start of the motion rather than by the trajectory's roughness.",
            "Our absolute errors and torques differ from the paper's because the simulated Panda has an exact "
            "model, no friction and no sensor noise, and our demonstration is a synthetic one.",
        )
    )

    jerk = p0["jerk"]
    orders = math.log10(jerk["all"]["demonstration"]["mav"] / jerk["all"]["optimized"]["mav"])
    claims.append(
        _claim(
            "000",
            "The optimization reduces the jerk MAV by five to six orders of magnitude (Sec. VI-D).",
            "log10(MAV demonstrated / MAV optimized) >= 5",
            orders >= 5,
            f"{orders:.2f} orders of magnitude",
            f"We get {orders:.1f} orders: the demonstration's jerk is taken by finite differences at "
            f"{p0['rate_hz']:.0f} Hz, and "
            "finite-difference jerk of the same tremor grows as the cube of the rate, so a 1 kHz recording such as "
            "the paper's shows a larger demonstrated jerk and a larger ratio.",
            partly=3 <= orders < 5,
        )
    )
    levels = [jerk[k]["demonstration"]["mav"] for k in ("minimum", "intermediate", "highest")]
    claims.append(
        _claim(
            "000",
            "Demonstrations are less sharp where the hand is stiffer (Sec. VI-D, Fig. 21(a)).",
            "demonstrated jerk MAV: minimum > intermediate > highest stiffness level",
            levels[0] > levels[1] > levels[2],
            "MAV " + ", ".join(f"{v:.3g}" for v in levels) + " m/s^3",
            "Our synthetic demonstration does not show it.",
            "This holds in our synthetic demonstration because its generator moves more slowly in the accurate "
            "zones; it checks the metric, not human behaviour.",
        )
    )
    optimized_levels = [jerk[k]["optimized"]["mav"] for k in ("minimum", "intermediate", "highest")]
    spread = max(optimized_levels) / min(optimized_levels)
    claims.append(
        _claim(
            "000",
            "After the optimization the jerk no longer depends on the stiffness level (Fig. 21(c)).",
            "optimized jerk MAV of the three levels within a factor 2 of one another",
            spread <= 2.0,
            "MAV " + ", ".join(f"{v:.3g}" for v in optimized_levels) + " m/s^3",
            "The optimized spline keeps a level-dependent jerk on our demonstration.",
        )
    )
    ori = p0["orientation"]
    claims.append(
        _claim(
            "000",
            "With orientation, the optimized trajectory stays within the 0.1-1 degree bounds and loses the "
            "oscillations of the demonstrated orientation (Sec. V-B, Fig. 17).",
            "orientation max deviation / rho <= 1 + 1e-6, and angular jerk MAV lower than the demonstration's",
            ori["max_violation_ratio"] <= 1 + 1e-6
            and ori["angular_jerk_mav_optimized"] < ori["angular_jerk_mav_demonstration"],
            f"max deviation / rho {ori['max_violation_ratio']:.6f} ({ori['max_deviation_deg']:.3f} deg), angular "
            f"jerk MAV {ori['angular_jerk_mav_demonstration']:.3g} -> {ori['angular_jerk_mav_optimized']:.3g} "
            f"rad/s^3, N + 1 = {ori['n_control_points']}",
            "The orientation leaves its bounds or keeps its oscillations.",
        )
    )
    st = p0["stiffness"]
    claims.append(
        _claim(
            "000",
            "The stiffness estimated from sEMG follows the requested levels (Fig. 12).",
            "correlation between sEMG stiffness and the generating profile >= 0.9",
            st["semg_correlation"] >= 0.9,
            f"correlation {st['semg_correlation']:.3f}, RMS error {st['semg_rms_error']:.3f}",
            "The sEMG chain does not recover the profile that generated the synthetic sEMG.",
            "On synthetic sEMG this checks the chain (filters, envelope, MVC normalization), not a person's "
            "ability to modulate stiffness.",
        )
    )

    tf = p1["target_following"]
    dsj_s = {law: tf[law]["with_tremor"]["dsj_phase"] for law in ("gn", "lqt", "vm")}
    orders_gn = math.log10(dsj_s["gn"] / dsj_s["lqt"])
    paper = paper_values()
    paper_orders = math.log10(paper["p001.table1.gn.dsj_phase"].value / paper["p001.table1.lqt.dsj_phase"].value)
    lqt_still = tf["lqt"]["without_tremor"]["dsj_phase"]
    claims.append(
        _claim(
            "001",
            "LQT's phase is smoother than Gauss-Newton's by orders of magnitude (Table I: DSJ(s) 1.02e14 "
            "against 3.61e9).",
            "log10(DSJ(s) GN / DSJ(s) LQT) >= 2 in target following",
            orders_gn >= 2,
            f"{orders_gn:.1f} orders (paper: {paper_orders:.1f})",
            "The simulated LQT phase is not much smoother than GN's.",
            f"The gap is {orders_gn:.1f} rather than {paper_orders:.1f} orders because LQT's DSJ(s) is set by its "
            f"start-up from rest, under-damped at c2 = {p1['settings']['target_following']['c2']:g} (Fig. 3): "
            f"{lqt_still:.3g} without tremor against {dsj_s['lqt']:.3g} with it.",
        )
    )
    claims.append(
        _claim(
            "001",
            "The virtual mechanism's phase lies between GN's and LQT's (Table I: DSJ(s) 1.22e11).",
            "DSJ(s): GN > VM > LQT",
            dsj_s["gn"] > dsj_s["vm"] > dsj_s["lqt"],
            "DSJ(s) GN {gn:.3g}, VM {vm:.3g}, LQT {lqt:.3g}".format(**dsj_s),
            "Our VM (eq. 20 with the admittance's K and B) passes the user's tangential velocity straight into "
            "s_dot, so the tremor reaches its phase almost as it reaches GN's.",
            partly=dsj_s["vm"] > dsj_s["lqt"] and dsj_s["gn"] / dsj_s["vm"] < 10,
        )
    )
    errors = {law: tf[law]["with_tremor"]["mean_error_m"] for law in ("gn", "lqt", "vm", "gc")}
    claims.append(
        _claim(
            "001",
            "GN, LQT, VM and GC reach similar mean errors (Table I: 2.2-2.5 cm).",
            "largest mean error <= 1.25 x the smallest",
            max(errors.values()) <= 1.25 * min(errors.values()),
            ", ".join(f"{k.upper()} {100 * v:.2f} cm" for k, v in errors.items()),
            "The mean errors differ by more than 25 % between laws.",
            "Our errors are smaller than the paper's because the simulated user tracks the target perfectly "
            "except for a reaction delay and tremor.",
        )
    )
    dsj_x = {law: tf[law]["with_tremor"]["dsj_position"] for law in ("gn", "lqt", "vm", "gc")}
    cr_x = p1["center_reaching"]
    center_x_ratio = cr_x["gn"]["dsj_position"] / cr_x["lqt"]["dsj_position"]
    dsj_x0 = {law: tf[law]["without_tremor"]["dsj_position"] for law in ("gn", "lqt", "vm", "gc")}
    claims.append(
        _claim(
            "001",
            "LQT also gives the smoothest end-effector motion (Table I: DSJ(x) 7.40e15 against 5.44e16 for GN "
            "and 1.18e17 for GC).",
            "DSJ(x): LQT below GN, VM and GC by at least 20 %",
            all(dsj_x["lqt"] < 0.8 * dsj_x[k] for k in ("gn", "vm", "gc")),
            "with tremor "
            + ", ".join(f"{k.upper()} {v:.3g}" for k, v in dsj_x.items())
            + "; without tremor "
            + ", ".join(f"{k.upper()} {v:.3g}" for k, v in dsj_x0.items()),
            "In simulation the end effector's jerk comes from the user's hand through the admittance, and away from "
            "an EDS the fixture's spring passes on the phase's jitter only as K times a tiny step of mu(s), so DSJ(x) "
            "is the same for every law with or without tremor (near the EDS, in center reaching, GN's DSJ(x) is "
            f"{center_x_ratio:.0f} times LQT's); the paper's differences away from an EDS need effects we do not "
            "model (sensor noise fed back through the force, the real robot's dynamics).",
        )
    )
    force = {law: tf[law]["with_tremor"]["force_off_tangent_mean"] for law in ("gn", "lqt", "vm", "gc")}
    claims.append(
        _claim(
            "001",
            "Without a fixture (GC) the user spends more force holding the end effector on the curve (Fig. 6(c)-(d)).",
            "||F|| - |F_tau| of GC above GN, LQT and VM",
            all(force["gc"] > force[k] for k in ("gn", "lqt", "vm")),
            ", ".join(f"{k.upper()} {v:.3g} N" for k, v in force.items()),
            "Our simulated user is a spring toward a target that lies on the curve, so it never has to hold the "
            "end effector against a drift off the curve, and the GC robot renders the same light admittance; the "
            "paper's larger GC effort comes from a person stabilizing the real arm's inertia and friction, which the "
            "simulation does not contain.",
        )
    )

    cr = p1["center_reaching"]
    ratio_angle = cr["gn"]["pooled_force_angle_rate_p95_near_eds"] / cr["lqt"]["pooled_force_angle_rate_p95_near_eds"]
    claims.append(
        _claim(
            "001",
            "Near the EDS the force direction changes abruptly under GN and not under LQT (Fig. 5(c), 5(e)).",
            "95th percentile of d angle(F)/dt near the EDS: GN >= 5 x LQT",
            ratio_angle >= 5,
            f"GN {cr['gn']['pooled_force_angle_rate_p95_near_eds']:.3g} rad/s, LQT "
            f"{cr['lqt']['pooled_force_angle_rate_p95_near_eds']:.3g} rad/s (x{ratio_angle:.1f}); medians "
            f"{cr['gn']['pooled_force_angle_rate_median_near_eds']:.3g} and "
            f"{cr['lqt']['pooled_force_angle_rate_median_near_eds']:.3g} rad/s",
            "GN's force direction is not markedly rougher than LQT's near the EDS in our runs.",
            "As in the paper's box plots the difference is in the spread: the medians are close, the upper tail "
            "under GN is an order of magnitude higher.",
        )
    )
    ratio_rate = cr["gn"]["pooled_force_rate_median_near_eds"] / cr["lqt"]["pooled_force_rate_median_near_eds"]
    claims.append(
        _claim(
            "001",
            "The rate of change of |F| is similar for GN and LQT (Fig. 5(d)).",
            "median d|F|/dt near the EDS within a factor 2",
            0.5 <= ratio_rate <= 2.0,
            f"GN / LQT = {ratio_rate:.2f}",
            "The force magnitude rates differ by more than a factor 2.",
        )
    )
    phase_ratio = cr["gn"]["max_phase_rate"] / cr["lqt"]["max_phase_rate"]
    claims.append(
        _claim(
            "001",
            "Near the EDS GN's phase rate grows without bound (eq. 10) while LQT's stays bounded.",
            "max |s_dot|: GN >= 100 x LQT in center reaching",
            phase_ratio >= 100,
            f"GN {cr['gn']['max_phase_rate']:.3g} m/s, LQT {cr['lqt']['max_phase_rate']:.3g} m/s",
            "GN's phase rate is not much higher than LQT's in our center reaching.",
        )
    )
    fig3 = p1["fig3"]
    dips = [fig3[f"{c2:g}"]["min_over_peak"] for c2 in (2.0, 0.14, 0.02)]
    claims.append(
        _claim(
            "001",
            "Lowering c2 makes the LQT phase velocity reverse before settling (Fig. 3).",
            "min(s_dot) / max(s_dot) falls as c2 falls (2.0, 0.14, 0.02), and is below -0.1 at c2 = 0.02",
            dips[0] > dips[1] > dips[2] and dips[2] < -0.1,
            "min / peak = " + ", ".join(f"{v:.2f}" for v in dips),
            "The reversal does not grow as c2 falls.",
        )
    )
    return claims
