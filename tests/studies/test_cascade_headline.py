"""compare-cascades' closing lines (:func:`orchestrate.studies.headlines.cascade_headline`), on rows
written here by hand where the right conclusion is known: the faster law first, an unsettled law named
and not ranked, the least energy drawn, the time at the voltage limit only where there was some."""

from __future__ import annotations

import math

from orchestrate.studies.headlines import cascade_headline


def _row(law, settle, drawn, v=12.0, sat=0.0, i=3.0):
    return {"law": law, "controller": "x", "settling_time_s": settle, "energy_drawn_J": drawn,
            "peak_abs_V_V": v, "saturated_s": sat, "peak_abs_i_A": i}


def test_the_faster_law_comes_first_and_the_least_energy_is_named():
    lines = cascade_headline([_row("PI cascade", 7.25, 40.0, sat=0.12), _row("voltage law", 5.5, 55.5, v=9.0)])
    assert lines[0] == "compare-cascades: 2 law(s)"
    assert lines[1] == "  settling (1 cm, 1 deg), fastest first: voltage law 5.5 s, PI cascade 7.25 s"
    assert lines[2] == "  least energy drawn: PI cascade 40 J (voltage law 55.5 J)"
    assert lines[3] == "  peak |V|, |i|: PI cascade 12 V (0.12 s at the limit), 3 A, voltage law 9 V, 3 A"
    assert len(lines) == 4      # a headline, not the table


def test_a_law_that_did_not_settle_is_named_and_not_ranked():
    lines = cascade_headline([_row("a", None, 1.0), _row("b", 3.0, math.nan)])
    assert "  settling (1 cm, 1 deg), fastest first: b 3 s" in lines
    assert "  did not settle: a" in lines
    assert "  least energy drawn: a 1 J" in lines        # b's NaN energy is no minimum


def test_no_rows_is_said_not_hidden():
    assert cascade_headline([]) == ["compare-cascades: no runs"]
