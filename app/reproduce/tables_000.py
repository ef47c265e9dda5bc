"""Paper 000's tables, ours next to the paper's, each with a note on how ours differ."""

from __future__ import annotations

from app.reproduce.paper import paper_values
from app.reproduce.rows import Table

__all__ = ["TABLE3_ROWS", "tables_000"]

TABLE3_ROWS = (
    ("approximated", "approximated (lambda = 0)"),
    ("smoothing", "smoothing (lambda = 1e-5)"),
    ("constrained_rho", "constrained, rho = rho*"),
    ("constrained_half_rho", "constrained, rho = rho*/2"),
    ("constrained_double_rho", "constrained, rho = 2 rho*"),
)


def _table1(m: dict) -> dict:
    t = Table(
        m,
        "p000-table1",
        "Paper 000, Table I: peak absolute joint tracking error and torque, executing the demonstrated and the "
        "optimized trajectory on the simulated Panda",
        "000 Table I",
    )
    for quantity, label, unit in (
        ("pav_tracking_error", "PAV tracking error", "rad"),
        ("pav_torque", "PAV torque", "N m"),
        ("pav_torque_without_gravity", "PAV torque without gravity, tau - g(q)", "N m"),
    ):
        paper_quantity = "pav_torque" if quantity == "pav_torque_without_gravity" else quantity
        for i in range(7):
            a, b = f"p000.table1.original.{quantity}.{i}", f"p000.table1.optimized.{quantity}.{i}"
            pa, pb = f"p000.table1.original.{paper_quantity}.{i}", f"p000.table1.optimized.{paper_quantity}.{i}"
            delta = f"p000.table1.delta.{paper_quantity}.{i}"
            t.add(
                f"joint {i + 1}", f"{label}, original", unit, "value", [a], [pa] if quantity == paper_quantity else ()
            )
            t.add(
                f"joint {i + 1}", f"{label}, optimized", unit, "value", [b], [pb] if quantity == paper_quantity else ()
            )
            t.add(f"joint {i + 1}", f"{label}, Delta", "%", "percent_change", [a, b], [delta], paper_op="value")
    return t.table


def _table2(m: dict) -> dict:
    t = Table(m, "p000-table2", "Paper 000, Table II: norm of velocity and acceleration", "000 Table II")
    for name, label, unit in (
        ("peak_speed", "speed, peak", "m/s"),
        ("mean_speed", "speed, mean", "m/s"),
        ("peak_acceleration", "acceleration, peak", "m/s^2"),
        ("mean_acceleration", "acceleration, mean", "m/s^2"),
        ("path_length_m", "path length", "m"),
    ):
        a, b = f"p000.table2.original.{name}", f"p000.table2.optimized.{name}"
        printed = f"p000.table2.change.{name}"
        has_paper = name != "path_length_m"
        t.add(label, "original", unit, "value", [a], [a] if has_paper else ())
        t.add(label, "optimized", unit, "value", [b], [b] if has_paper else ())
        if printed in paper_values():  # Sec. VI-B prints these changes: read as printed
            t.add(label, "change", "%", "percent_change", [a, b], [printed], paper_op="value")
        else:
            t.add(label, "change", "%", "percent_change", [a, b], [a, b] if has_paper else ())
    return t.table


def _table3(m: dict, key: str, title: str) -> dict:
    t = Table(m, f"p000-{key.replace('_', '-')}", title, "000 Table III")
    for name, label in TABLE3_ROWS:
        t.add(label, "J1", "m^2", "value", [f"p000.{key}.{name}.J1"], [f"p000.table3.{name}.J1"])
        t.add(label, "J2", "m^2", "value", [f"p000.{key}.{name}.J2"], [f"p000.table3.{name}.J2"])
        t.add(
            label,
            "J2 / J2(smoothing)",
            "",
            "ratio",
            [f"p000.{key}.{name}.J2", f"p000.{key}.smoothing.J2"],
            [f"p000.table3.{name}.J2", "p000.table3.smoothing.J2"],
        )
        t.add(label, "N + 1", "", "value", [f"p000.{key}.{name}.n_control_points"])
    return t.table


def _jerk(m: dict) -> dict:
    t = Table(
        m,
        "p000-jerk",
        "Paper 000, Sec. VI-D and Fig. 21: jerk MAV and MHAV by requested stiffness level",
        "000 Sec. VI-D",
    )
    for level in ("minimum", "intermediate", "highest", "all"):
        for stat, label in (("mav", "MAV"), ("mhav_printed", "MHAV as printed"), ("mhav", "MHAV, Tukey fence")):
            for which in ("demonstration", "optimized"):
                name = "demonstrated" if which == "demonstration" else "optimized"
                t.add(
                    f"{level} stiffness",
                    f"jerk {label}, {name}",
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
        )
    return t.table


def _control_points(m: dict) -> dict:
    t = Table(m, "p000-control-points", "Our sweep: Alg. 1's N + 1 against the tolerance scale", "000 Alg. 1")
    for k, scale in enumerate(m["p000"]["control_points"]["rho_scale"]):
        t.add(f"rho = {scale:g} rho*", "N + 1", "", "value", [f"p000.control_points.n_control_points.{k}"])
        t.add(f"rho = {scale:g} rho*", "J2", "m^2", "value", [f"p000.control_points.J2.{k}"])
    return t.table


def _constraint_types(m: dict) -> dict:
    t = Table(m, "p000-constraint-types", "Paper 000, Sec. III-B: the three constraint types", "000 Sec. III-B")
    for kind in ("ball", "box", "cylinder"):
        path = f"p000.constraint_types.{kind}"
        t.add(kind, "constrained solve", "s", "value", [f"{path}.solve_seconds"])
        t.add(kind, "J1", "m^2", "value", [f"{path}.J1"])
        t.add(kind, "J2", "m^2", "value", [f"{path}.J2"])
        t.add(kind, "N + 1", "", "value", [f"{path}.n_control_points"])
    return t.table


def _pick_and_place(m: dict) -> dict:
    t = Table(
        m, "p000-pick-and-place", "Paper 000, Sec. III-C, Figs. 4-7: the pick-and-place example", "000 Sec. III-C"
    )
    t.add("input", "samples", "", "value", ["p000.pick_and_place.n_samples"], ["p000.pick_and_place.n_samples"])
    t.add("Alg. 1", "minimum feasible N", "", "value", ["p000.pick_and_place.N"], ["p000.pick_and_place.N"])
    t.add("Alg. 1", "lambda", "", "value", ["p000.pick_and_place.lambda"], ["p000.pick_and_place.lambda"])
    for name in ("approximating", "constrained", "smoothing"):
        path = f"p000.pick_and_place.{name}"
        t.add(name, "J1", "m^2", "value", [f"{path}.J1"])
        t.add(name, "J2", "m^2", "value", [f"{path}.J2"])
        t.add(name, "max deviation / rho", "", "value", [f"{path}.max_violation_ratio"])
        t.add(name, "mean ||ds/du||", "m", "value", [f"{path}.mean_first_derivative"])
        t.add(name, "mean ||d2s/du2||", "m", "value", [f"{path}.mean_second_derivative"])
    t.add("input", "mean ||ds/du||", "m", "value", ["p000.pick_and_place.input.mean_first_derivative"])
    t.add("input", "mean ||d2s/du2||", "m", "value", ["p000.pick_and_place.input.mean_second_derivative"])
    return t.table


def _two_way(m: dict) -> dict:
    t = Table(
        m, "p000-two-way", "Paper 000, Fig. 16: outbound and return legs of the tilted welding path", "000 Fig. 16"
    )
    for side in ("left", "right"):
        for which in ("demonstrated", "optimized"):
            t.add(
                f"{side} excursion",
                f"mean gap, {which}",
                "mm",
                "mm",
                [f"p000.orientation.two_way.{side}.{which}_gap_m"],
            )
    return t.table


def _median_ratio(ours: list, theirs: list) -> float:
    ratios = sorted(a / b for a, b in zip(ours, theirs, strict=True))
    return ratios[len(ratios) // 2]


def _notes(m: dict) -> dict[str, str]:
    """One sentence per table: where ours and the paper's differ, and why."""
    paper = paper_values()
    p0 = m["p000"]
    error_ratio = _median_ratio(
        p0["table1"]["original"]["pav_tracking_error"],
        [paper[f"p000.table1.original.pav_tracking_error.{i}"].value for i in range(7)],
    )
    rate = p0["rate_hz"]
    one = p0["table3_one_n"]
    return {
        "p000-table1": f"Our peak errors are {error_ratio:.2g} times the paper's (median over joints): the simulated "
        "Panda has an exact model, no friction, no sensor noise and no delay, and executes a synthetic "
        "demonstration of another path. Our commanded torque includes the gravity load g(q), which sets the peak "
        "of the shoulder joints whatever the trajectory; the rows without gravity subtract g(q) of the Pinocchio "
        "model at the measured joint positions. The paper's Delta % is its printed column.",
        "p000-table2": "The paper prints no unit; ours are m/s and m/s^2 on a slower synthetic demonstration sampled "
        f"at {rate:.0f} Hz, so only the changes compare. The paper's changes are those printed in Sec. VI-B.",
        "p000-table3": "With Alg. 1's N + 1 per row each spline has its own basis; the one-basis table below is the "
        "comparison of lambda and rho alone.",
        "p000-table3-one-n": "Every spline on the N + 1 Alg. 1 needs for rho*/2; the constrained spline at rho* has "
        f"{one['constrained_rho']['J2'] / one['smoothing']['J2']:.2g} times the smoothing spline's J2 (paper: "
        f"{paper['p000.table3.constrained_rho.J2'].value / paper['p000.table3.smoothing.J2'].value:.2g}), so the "
        "constraints act on this sample.",
        "p000-jerk": "The paper reports box plots over ten subjects; ours is one synthetic demonstration, its jerk by "
        f"finite differences at {rate:.0f} Hz. MHAV as printed averages the values above 1.5 times the "
        "interquartile range; the Tukey-fence reading (above Q3 + 1.5 IQR) is 0 wherever no value is an outlier.",
        "p000-control-points": "The paper gives no such sweep and states no trend in it; shown for the reader.",
        "p000-constraint-types": "Times are wall-clock times of the constrained solve in this run, on a shared "
        "machine.",
        "p000-pick-and-place": "The paper's input trajectory is not published; ours is a stand-in with 145 samples "
        "(spline_experiments.pick_and_place_input), so N differs.",
        "p000-two-way": "Mean distance from each sample of the return leg to the outbound leg of the same excursion, "
        "over the samples more than 2 cm from home and from the welding point (away from the turns).",
    }


def tables_000(measured: dict) -> list[dict]:
    """Paper 000's tables, each with its note."""
    tables = [
        _table1(measured),
        _table2(measured),
        _table3(
            measured,
            "table3",
            "Paper 000, Table III: J1 and J2, each spline with the N + 1 Alg. 1 finds for its tolerance",
        ),
        _table3(
            measured,
            "table3_one_n",
            "Paper 000, Table III on one basis: every spline with the N + 1 that Alg. 1 needs for rho*/2",
        ),
        _jerk(measured),
        _control_points(measured),
        _constraint_types(measured),
        _pick_and_place(measured),
        _two_way(measured),
    ]
    notes = _notes(measured)
    for table in tables:
        table["note"] = notes[table["id"]]
    return tables
