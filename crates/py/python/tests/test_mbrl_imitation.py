"""Model-based agents and imitation learning from Python (gprl.mbrl, gprl.agents.imitate)."""

import json
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest

import gprl
from gprl import agents, mbrl


def test_mbrl_presets_and_config():
    names = mbrl.presets()
    for plant in ("pendulum-swingup", "cartpole-swingup", "qube-swingup"):
        for model in ("sim2gp", "sim2gp-nlm", "nlm", "gp", "ensemble", "nominal"):
            assert f"{plant}-{model}" in names
    text = mbrl.preset_config("pendulum-swingup-sim2gp")
    assert "[model]" in text and "[mbrl]" in text
    with pytest.raises(ValueError, match="unknown preset"):
        mbrl.preset_config("no-such-preset")


def test_mbrl_run_writes_the_folder_and_reports_every_episode(tmp_path):
    seen = []
    out = tmp_path / "pend"
    s = mbrl.run("pendulum-swingup-sim2gp", seed=0, episodes=1, out=str(out), progress=seen.append)
    assert s["model"] == "sim2gp" and s["seed"] == 0
    assert len(s["returns"]) == s["random_episodes"] + 1
    assert [e["episode"] for e in seen] == list(range(len(s["returns"])))
    assert seen[0]["phase"] == "random" and seen[-1]["phase"] == "model"
    assert seen[-1]["effective_dim"] is not None
    # SIM2GP's effective dimension is at most its number of physical parameters.
    assert 0.0 < s["final_effective_dim"] <= s["physical_params"] + 1e-9
    for f in ("config.toml", "episodes.csv", "bands.csv", "run.json", "summary.json"):
        assert (out / f).exists(), f
    assert mbrl.load_summary(str(out)) == s
    # The same seed gives the same returns (no folder: nothing written).
    again = mbrl.run("pendulum-swingup-sim2gp", seed=0, episodes=1, progress=False)
    assert again["returns"] == s["returns"]
    with pytest.raises(ValueError, match="not empty|exists"):
        mbrl.run("pendulum-swingup-sim2gp", seed=0, episodes=1, out=str(out), progress=False)
    assert (out / "model.json").exists()


def test_a_reloaded_model_based_agent_acts_and_swings_up(tmp_path):
    out = tmp_path / "pend"
    mbrl.run("pendulum-swingup-sim2gp", seed=0, episodes=1, out=str(out), progress=False)
    agent = mbrl.load_run(str(out))
    assert agent.plant == "pendulum-swingup" and agent.state_dim == 2
    lo, hi = agent.action_bounds()
    ep = agent.run_episode(seed=11)
    assert ep["solved"], ep["episode_return"]
    assert ep["length"] == len(ep["actions"]) == len(ep["states"]) - 1
    assert agent.run_episode(seed=11) == ep, "the same seed gives the same episode"
    agent.reset(seed=11)
    a = agent.act(ep["states"][0])
    assert a.dtype == np.float64 and a.shape == lo.shape
    assert np.all(lo <= a) and np.all(a <= hi)
    assert np.array_equal(a, ep["actions"][0])
    sampled = mbrl.load_run(str(out), model="sample", seed=3)
    assert sampled.run_episode(seed=11)["length"] == ep["length"]
    with pytest.raises(ValueError):
        agent.act([0.0])
    with pytest.raises(ValueError):
        agent.act([np.nan, 0.0])
    with pytest.raises(ValueError, match="model"):
        mbrl.load_run(str(out), model="median")
    with pytest.raises((ValueError, OSError)):
        mbrl.load_run(str(tmp_path / "missing"))
    # A model file for another plant is refused.
    other = tmp_path / "qube"
    mbrl.run("qube-swingup-nominal", seed=0, episodes=1, out=str(other), progress=False)
    (out / "model.json").unlink()
    (out / "model.json").write_bytes((other / "model.json").read_bytes())
    with pytest.raises(ValueError, match="model file is for"):
        mbrl.load_run(str(out))


def test_mbrl_bad_input():
    with pytest.raises(ValueError):
        mbrl.run()
    with pytest.raises(ValueError):
        mbrl.run("pendulum-swingup-sim2gp", config="x = 1")
    with pytest.raises(ValueError, match="unknown field|unknown"):
        mbrl.run(config=mbrl.preset_config("pendulum-swingup-sim2gp") + "\nbogus = 1\n")
    text = mbrl.preset_config("pendulum-swingup-sim2gp").replace(
        'plant = "pendulum-swingup"', 'plant = "moon-lander"')
    with pytest.raises(ValueError, match="moon-lander"):
        mbrl.run(config=text, progress=False)
    with pytest.raises(TypeError):
        mbrl.run("pendulum-swingup-sim2gp", seed="zero")


def test_mbrl_ctrl_c_stops_after_the_episode_and_keeps_the_partial_run(tmp_path):
    out = tmp_path / "run"
    code = (
        "import gprl.mbrl as M\n"
        "try:\n"
        f"    M.run('cartpole-swingup-sim2gp', seed=0, episodes=50, out={str(out)!r}, progress=False)\n"
        "except KeyboardInterrupt:\n"
        "    print('INTERRUPTED', flush=True)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    time.sleep(4.0)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=300)
    assert "INTERRUPTED" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert 1 <= len(summary["returns"]) < summary["random_episodes"] + 50


def _pendulum_demos(path, episodes=2):
    """A small demonstration file of an energy-pumping swing-up controller on Pendulum-v1 (gprl's
    demos format, as ``gprl demos record`` writes it)."""
    env = gym.make("gprl/Pendulum-v1")
    eps = []
    for i in range(episodes):
        obs, _ = env.reset(seed=100 + i)
        rec = {"obs": [], "actions": [], "rewards": [], "next_obs": [], "terminated": False,
               "truncated": False}
        while True:
            c, s, w = (float(x) for x in obs)
            th = np.arctan2(s, c)
            energy = 0.5 * w * w + 10.0 * (c - 1.0)
            u = -2.0 * energy * np.sign(w) if c < 0.9 else -10.0 * th - 2.0 * w
            a = np.array([np.clip(u, -2.0, 2.0)], dtype=np.float32)
            nxt, r, term, trunc, _ = env.step(a)
            rec["obs"].append([float(x) for x in obs])
            rec["actions"].append([float(a[0])])
            rec["rewards"].append(float(r))
            rec["next_obs"].append([float(x) for x in nxt])
            obs = nxt
            if term or trunc:
                rec["terminated"], rec["truncated"] = bool(term), bool(trunc)
                break
        eps.append(rec)
    doc = {"format": "gprl-demos", "version": 1, "env": "Pendulum-v1", "obs_dim": 3, "action_dim": 1,
           "action_low": [-2.0], "action_high": [2.0], "expert": "test:energy-pumping", "seed": 100,
           "episodes": eps}
    path.write_text(json.dumps(doc))
    return path


def test_imitation_config_checks_the_demonstrations(tmp_path):
    demos = _pendulum_demos(tmp_path / "demos.json")
    text = agents.imitation_config("csil", "Pendulum-v1", str(demos), seed=3, steps=500)
    assert 'env = "Pendulum-v1"' in text and "seed = 3" in text
    with pytest.raises(ValueError, match="gail"):
        agents.imitation_config("gail", "Pendulum-v1", str(demos))
    with pytest.raises(ValueError, match="n_demos"):
        agents.imitation_config("bc", "Pendulum-v1", str(demos), n_demos=5)
    with pytest.raises(ValueError):
        agents.imitation_config("bc", "MountainCarContinuous-v0", str(demos))
    with pytest.raises(ValueError, match="discrete"):
        agents.imitation_config("bc", "CartPole-v1", str(demos))
    with pytest.raises(ValueError):
        agents.imitation_config("bc", "Pendulum-v1", str(tmp_path / "missing.json"))


def test_bc_and_csil_train_reload_and_act(tmp_path):
    demos = _pendulum_demos(tmp_path / "demos.json")
    bc = agents.imitate("bc", "Pendulum-v1", str(demos), seed=0, bc_steps=300,
                        out=str(tmp_path / "bc"), progress=False)
    assert bc["agent"] == "BC" and bc["eval"]["episodes"] == 10
    csil = agents.imitate("csil", "Pendulum-v1", str(demos), seed=0, steps=600, bc_steps=300,
                          learning_starts=200, out=str(tmp_path / "csil"), progress=False)
    assert csil["agent"] == "CSIL" and csil["train_steps"] == 600
    agent = agents.load_run(str(tmp_path / "csil"))
    env = gym.make("gprl/" + agent.env_id)
    obs, _ = env.reset(seed=0)
    a = agent.act(obs)
    assert a.shape == (1,) and env.action_space.contains(a)
    r = agents.evaluate(str(tmp_path / "csil"), episodes=2)
    assert r["episodes"] == 2


def test_tabular_csil_matches_the_reference_in_the_nominal_columns():
    t = agents.tabular_csil()
    for method in ("expert", "bc", "csil"):
        for setting in ("sparse-nominal", "dense-nominal"):
            assert abs(t["table"][method][setting] - t["reference"][method][setting]) < 5e-4
    with pytest.raises(ValueError, match="demo_rng"):
        agents.tabular_csil(demo_rng="mt19937")
