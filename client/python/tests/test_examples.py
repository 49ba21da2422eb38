"""The examples (client/python/examples) and the README's Python example run
and learn, against embedded servers."""

import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR, server_bin

EXAMPLES = os.path.join(SOURCE_DIR, "client", "python", "examples")


def run(args, timeout=120):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p),
               UMWELT_SERVER_BIN=server_bin())
    result = subprocess.run([sys.executable, *args], capture_output=True, text=True,
                            timeout=timeout, env=env, cwd=SOURCE_DIR, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def test_q_learning_learns():
    out = run([os.path.join(EXAMPLES, "q_learning.py"), "--episodes", "12", "--ticks", "300",
               "--eval", "2"])
    returns = [float(m) for m in re.findall(r"return +(-?[0-9.]+)", out)]
    assert len(returns) == 12
    assert sum(returns[-3:]) > sum(returns[:3])  # from bumping about to foraging
    assert "food per episode on 2 new seeds" in out


def test_vector_q_learning_plays_many_sessions_at_once():
    out = run([os.path.join(EXAMPLES, "vector_q_learning.py"), "--envs", "8", "--steps", "600",
               "--ticks", "100"])
    # An episode is 100 steps and the step that resets it: 5 of each env.
    assert "4800 agent-steps" in out and "40 episodes" in out
    first, last = map(float, re.search(r"first mean return (-?[0-9.]+), last (-?[0-9.]+)",
                                       out).groups())
    assert last > first


def test_bad_arguments_exit_2():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    for args in (["--episodes", "0"], ["--seed", "-1"], ["--bogus"]):
        result = subprocess.run([sys.executable, os.path.join(EXAMPLES, "q_learning.py"), *args],
                                capture_output=True, text=True, timeout=30, env=env,
                                check=False)
        assert result.returncode == 2 and args[0] in result.stderr


def test_the_readme_example_trains():
    with open(os.path.join(SOURCE_DIR, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    assert len(code.strip().splitlines()) <= 10
    out = run(["-c", code])
    returns = [float(m) for m in re.findall(r"return (-?[0-9.]+)", out)]
    assert len(returns) == 20 and sum(returns[-4:]) > sum(returns[:4])
