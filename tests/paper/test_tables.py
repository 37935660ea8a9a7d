"""The reports' one table helper: header, rule and rows, and a row of the wrong width refused."""

import pytest

from taichi_pend._paper._tables import markdown_table


def test_a_table_has_its_header_rule_and_rows():
    text = markdown_table(("N", "A0 / A_c"), [(10, "0.865"), (40, 0.869)])
    assert text.splitlines() == ["| N | A0 / A_c |", "|---|---|", "| 10 | 0.865 |", "| 40 | 0.869 |"]


def test_a_row_of_another_width_is_refused():
    with pytest.raises(ValueError, match="3 cells for 2 columns"):
        markdown_table(("N", "A0"), [(10, 0.8, "extra")])
