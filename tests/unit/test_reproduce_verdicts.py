"""The verdict tests can fail: ties, reversals and contradicting numbers are not reproduced."""

import math

import pytest

from app.reproduce.verdicts import (
    NOT_REPRODUCED,
    PARTLY,
    REPRODUCED,
    claim,
    differs_by,
    order_verdict,
    ordered_steps,
    within_points,
)


def test_a_tie_is_not_a_difference():
    """Equal values, or values closer than the margin, never count as larger or smaller."""
    assert not differs_by(1.0, 1.0)
    assert not differs_by(1.0 + 0.04, 1.0)  # within 5 %
    assert differs_by(1.06, 1.0)
    assert not differs_by(math.nan, 1.0) and not differs_by(1.0, None)


def test_the_table3_ordering_of_a_tied_report_is_not_reproduced():
    """The old report's J2 on one basis (constrained == smoothing at rho* and 2 rho*) fails the ordering."""
    tied = [3.915e04, 5069, 1896, 1892, 1892]  # lambda = 0, rho*/2, rho*, 2 rho*, smoothing
    assert ordered_steps(tied, increasing=False) == [True, True, False, False]
    assert order_verdict(tied, increasing=False) == PARTLY
    assert order_verdict([1.0, 1.0, 1.0], increasing=False) == NOT_REPRODUCED
    assert order_verdict([4.0, 3.0, 2.0, 1.0], increasing=False) == REPRODUCED


def test_the_old_reports_reversed_j1_middle_order_fails():
    """J1(rho*/2) = 0.00372 > J1(rho*) = 0.00281 is a reversal, whatever the ends do."""
    j1 = [0.003717, 0.002809, 0.002752, 0.002752]  # rho*/2, rho*, 2 rho*, smoothing
    assert ordered_steps(j1, increasing=True) == [False, False, False]
    assert order_verdict(j1, increasing=True) == NOT_REPRODUCED


@pytest.mark.parametrize(("ours", "theirs", "expected"), [([-70.0, -10.0], [-72.11, -7.69], [True, True]),
                                                        ([-3.0], [-72.11], [False])])  # fmt: skip
def test_per_joint_agreement_uses_percentage_points(ours, theirs, expected):
    """Joint 2's torque falling 3 % against the paper's -72.11 % is outside 25 points."""
    assert within_points(ours, theirs, 25.0) == expected


def test_a_claim_needs_a_known_verdict():
    """A misspelt verdict is refused with the valid ones named."""
    with pytest.raises(ValueError, match="not testable in simulation"):
        claim("000", "Sec. I", "quote", "check", "reproduced-ish", "evidence", "why")
