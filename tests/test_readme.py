"""The README's Python examples run as written; the training example's budget is cut to none
(``model.learn(300_000)`` -> ``model.learn(0)``: the model is built on the env as written;
tests/test_default_ppo.py trains that setup and checks that it learns)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    assert any("model.learn(300_000)" in b for b in blocks), "README lost its training example"
    ns = {"__name__": "readme"}  # the blocks run in order in one namespace, as in a session
    for code in blocks:
        code = code.replace("model.learn(300_000)", "model.learn(0)")
        exec(compile(code, str(README), "exec"), ns)
    assert ns["model"].num_timesteps == 0 and ns["model"].env.num_envs == 16
