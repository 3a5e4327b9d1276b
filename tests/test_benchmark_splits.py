"""The benchmark's splits: the cells and their labels."""

import pytest

from abs_gym.errors import ConfigError
from agents.benchmark.splits import SPLITS, BenchCell, split_cells


def test_test_in_is_the_papers_18_cells():
    cells = split_cells("test_in")
    assert len(cells) == 18
    assert len({c.key for c in cells}) == 18
    assert {c.options["tyre_model"] for c in cells} == {
        "stretched_string",
        "modified_string",
        "contact_mass",
    }
    assert all(c.seed == 1000 and c.env_kwargs == {} for c in cells)
    case = cells[0].case()
    assert case.reset_options() == cells[0].options


def test_unknown_split_and_bad_cell_are_refused():
    with pytest.raises(ConfigError, match="unknown split 'tset_in'"):
        split_cells("tset_in")
    with pytest.raises(ConfigError, match="unknown split"):
        BenchCell("validation", "x", "paper", {})
    assert "test_out" in SPLITS
