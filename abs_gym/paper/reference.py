"""The study's grid (tyre models, surfaces, wheels) and the paper's values (Tables 2-4)."""

from __future__ import annotations

from abs_gym.params.enums import TYRE_MODELS

MODELS = TYRE_MODELS
MODEL_LABEL = {
    "stretched_string": "Stretched string",
    "modified_string": "Modified stretched string",
    "contact_mass": "Contact mass",
}
SURFACES = ("dry", "wet", "snow")
WHEELS = ("FL", "FR", "RL", "RR")

# The paper's values (Tables 2-4), [m] and [N].
PAPER_TABLE2 = {
    "stretched_string": (25.82, 41.33, 82.83),
    "modified_string": (25.21, 40.16, 82.46),
    "contact_mass": (25.29, 40.26, 82.27),
}
PAPER_TABLE4 = {
    "stretched_string": (29.44, 49.12, 96.65),
    "modified_string": (25.5, 42.86, 89.01),
    "contact_mass": (25.55, 42.87, 88.87),
}
PAPER_TABLE3 = {
    "stretched_string": (2910.0, 3808.0, 1808.0, 1806.0),
    "modified_string": (3255.0, 4801.0, 1693.0, 1669.0),
    "contact_mass": (3281.0, 4762.0, 1678.0, 1656.0),
}
