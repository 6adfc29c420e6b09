import math

import pytest

from coil_lab.experiments.stats import fmt_p, summarise, welch_greater


def test_welch_one_sided_known_value():
    # The textbook example of Welch's test (Wikipedia, "Welch's t-test", example 1):
    # t = -2.46, df = 24.98, two-sided p = 0.021, so one-sided p(b > a) = 0.0106.
    a = [27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4]
    b = [27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4]
    p = welch_greater(b, a)
    assert p == pytest.approx(0.021 / 2, abs=5e-4)
    assert welch_greater(a, b) == pytest.approx(1 - p)


def test_welch_matches_hand_formula():
    a = [477.0, 470.0, 490.0, 480.0, 475.0, 474.0]
    b = [410.0, 420.0, 400.0, 430.0, 405.0, 420.0]
    ma, mb = sum(a) / 6, sum(b) / 6
    va = sum((x - ma) ** 2 for x in a) / 5
    vb = sum((x - mb) ** 2 for x in b) / 5
    t = (ma - mb) / math.sqrt(va / 6 + vb / 6)
    df = (va / 6 + vb / 6) ** 2 / ((va / 6) ** 2 / 5 + (vb / 6) ** 2 / 5)
    from scipy import stats

    assert welch_greater(a, b) == pytest.approx(stats.t.sf(t, df), rel=1e-9)


def test_undefined_cases_are_nan():
    assert math.isnan(welch_greater([1.0], [2.0, 3.0]))
    assert math.isnan(welch_greater([1.0, 1.0], [1.0, 1.0]))
    assert fmt_p(math.nan) == "n/a"


def test_summary():
    s = summarise([1.0, 2.0, 3.0, None, float("nan")])
    assert (s.mean, s.n) == (2.0, 3) and s.std == pytest.approx(1.0)
    assert s.fmt(2) == "2.00 ± 1.00"
    assert summarise([]).fmt() == "–"
