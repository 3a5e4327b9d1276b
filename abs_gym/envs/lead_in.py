"""The env's lead-ins through its step kernel.

``VehicleBatch.reset`` runs each lead-in (cruise to the brake application) with
``integrate.step_batch_serial``; an env gives its batch :class:`LeadIn` instead, which runs the
same physics steps through the env's own step kernel (``kernel.env_step_serial`` with an
empty task). Both are the same row function (``integrate.step_row``), so the state at brake
application is the same bit for bit; but the env's reset and its steps are then one compiled
kernel, not two machine compiles of the whole vehicle step (docs/performance.md, "The cold
start").
"""

from __future__ import annotations

import numpy as np

from abs_gym.envs.kernel import E_N, N_TERMS, env_step_serial

_NO_TASK = np.zeros(0)


class LeadIn:
    """``step_batch_serial``'s arguments, the rows' pressure programmes (``PM`` < 0).
    ``n_obs``: the width of the env's observation rows: the dummy task arrays have the types
    of the env step's, so that the call is the env step's specialisation."""

    def __init__(self, n_obs: int):
        self.n_obs = n_obs

    def __call__(self, X, RS, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, CMD, PM, dt, n_sub, BAD):
        if not (PM < 0.0).all():
            raise ValueError("LeadIn follows the rows' pressure programmes (PM < 0)")
        n = X.shape[0]
        env_step_serial(
            X, RS, np.zeros((n, E_N)), pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV,
            np.zeros((n, 4)), CMD, dt, n_sub, _NO_TASK, np.zeros((n, self.n_obs)),
            np.zeros((n, N_TERMS)), np.zeros((n, 2), dtype=np.bool_), BAD,
        )  # fmt: skip
