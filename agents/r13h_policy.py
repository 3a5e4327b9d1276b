"""UN R13-H criteria for any policy: the policy drives the env through each test run.

:func:`abs_gym.sim.r13h.run_r13h` scores a controller on the R13-H runs; with ``runner=`` the
runs are done by someone else. Here the runner is an env episode of the run with the policy
acting; the split-mu lane-keeping driver (:class:`abs_gym.sim.driver.LaneKeepingDriver`) steers
the env's car by setting its hand-wheel programme every driver period (as
``Simulator.run(driver=...)`` does).
The state is recorded after every env step (every 2 ms for the valve and pressure-rate modes;
the lock criterion wants 2 ms or finer). The env runs the scenario and friction map the runner
is given (``manoeuvre=`` a Scenario), so ``run_r13h``'s test conditions (``mu_low=`` ...) apply.
"""

from __future__ import annotations

import numpy as np

from abs_gym.params.enums import TyreModel
from abs_gym.physics import state as S
from abs_gym.sim import r13h as R
from abs_gym.sim.simulator import traces_from_record


def env_runner(policy, tyre_model: str, make_env, seed: int = 0):
    """A ``runner(name, label, scenario, friction_map, driver, **run_kw) -> traces`` for
    ``run_r13h``: episodes of ``policy`` in the env ``make_env()`` (e.g.
    ``agents.evaluate.make_eval_env``) that run exactly the ``scenario`` (speed, pressure
    programme) on the ``friction_map`` it is given, so every override of ``run_r13h``
    (``mu_low=``, ``p_full=``, ``v_max=``, ...) is honoured; ``run_kw``: the test runs'
    ``sensor``, ``faults`` and ``seed`` (the env's reset seed, default ``seed``). The runner's
    ``simulator`` is its env's plant: ``run_r13h`` uses it for the Appendix 2 sweeps and refuses
    plant overrides (make the env with them instead)."""
    env = make_env()
    core = env.unwrapped.core

    def run(name, label, scen, fmap, driver, sensor=None, faults=None, seed=seed):
        options = {"manoeuvre": scen, "surface": fmap, "tyre_model": tyre_model}
        if sensor is not None:
            options["sensor"] = sensor
        if faults is not None:
            options["faults"] = faults
        obs, _ = env.reset(seed=seed, options=options)
        policy.reset(env)
        b = core.batch
        x = b.X[0]
        if b.scenario(0) != scen or core.choices[0].surface != fmap:  # pragma: no cover
            raise RuntimeError(f"the env did not start the R13-H run {name}/{label} it was given")
        rows = [x.copy()]
        t_next = -np.inf  # the driver steers at once
        if driver is not None:
            driver.reset(x)
        while True:
            if driver is not None and x[S.S_T] >= t_next - 1e-9:
                b.ST[0][:] = 0.0
                b.SV[0][:] = driver.steer(x)
                t_next = x[S.S_T] + driver.period
            action, _ = policy.predict(obs)
            obs, _, te, tr, _ = env.step(action)
            rows.append(x.copy())
            if te or tr:
                break
        return traces_from_record(np.array(rows))

    run.name = getattr(policy, "name", "policy")
    run.simulator = core.batch.sim
    return run


def r13h_results(policy, tyre_models, make_env) -> dict:
    """{(tyre model, scenario): R13HResult} of ``policy`` driving the env ``make_env()``."""
    out = {}
    for m in tyre_models:
        m = TyreModel.parse(m).value
        runner = env_runner(policy, m, make_env)
        for name in R.R13H_SCENARIOS:
            out[(m, name)] = R.run_r13h(name, m, runner=runner)
    return out


def r13h_table(policy, tyre_models, make_env) -> str:
    """Markdown: per tyre model and scenario the verdict and the failed criteria."""
    name = getattr(policy, "name", "policy")
    res = r13h_results(policy, tyre_models, make_env)
    lines = [
        f"UN R13-H Annex 6 criteria, policy {name} (through the env)",
        "",
        "| tyre model | scenario | verdict | failed criteria (value vs limit) |",
        "|---|---|---|---|",
    ]
    for (m, scen), r in res.items():
        failed = [
            f"{c.name} {c.value:.3g} (needs {c.op} {c.limit:.3g})"
            for c in r.criteria
            if not c.passed
        ]
        if not r.preconditions_met:
            failed.append("test surfaces do not meet the preconditions (k_H, k_H/k_L)")
        lines.append(
            f"| {m} | {scen} | {'PASS' if r.passed else 'FAIL'} | {'; '.join(failed) or '-'} |"
        )
    return "\n".join(lines)
