"""Agents from Python: train from a preset, reload the run folder, act, evaluate."""

import gymnasium as gym
import numpy as np
import pytest

import gprl
from gprl import agents


def test_presets_listed():
    names = agents.presets()
    assert "cartpole-dqn-mlp" in names and "cartpole-random" in names
    assert "[agent]" in agents.preset_config("cartpole-dqn-mlp")


def test_train_reload_act_evaluate(tmp_path):
    seen = []
    out = tmp_path / "run"
    s = agents.train("cartpole-dqn-mlp", seed=0, episodes=5, out=str(out),
                     progress=lambda e, st, r: seen.append((e, st)))
    assert s["train_episodes"] == 5 and (out / "checkpoint.json").exists()
    agent = agents.load_run(str(out))
    env = gym.make("gprl/" + agent.env_id)
    obs, _ = env.reset(seed=0)
    a = agent.act(obs)
    assert isinstance(a, int) and env.action_space.contains(a)
    r = agents.evaluate(str(out), episodes=2)
    assert "mean_return" in r or "returns" in r
    with pytest.raises(ValueError):
        agent.act(np.zeros(3))
    with pytest.raises(ValueError):
        agents.train("no-such-preset")
    with pytest.raises(ValueError):
        agents.load_run(str(tmp_path / "missing"))


def test_ctrl_c_stops_training_and_keeps_the_partial_run(tmp_path):
    import json
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    code = (
        "import gprl.agents as A\n"
        "try:\n"
        f"    A.train('cartpole-dqn-mlp', seed=0, episodes=100000, out={str(out)!r}, progress=False)\n"
        "except KeyboardInterrupt:\n"
        "    print('INTERRUPTED', flush=True)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    time.sleep(3.0)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=60)
    assert "INTERRUPTED" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] == "training"
