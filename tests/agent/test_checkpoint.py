"""Checkpoint files and exported policies: round trip, atomicity, refusal of bad files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agent import CheckpointError, export_policy, load_policy
from agent.checkpoint import (
    CHECKPOINT_MAGIC,
    atomic_write_bytes,
    check_compatible,
    load_checkpoint,
    save_checkpoint,
)
from agent.ddpg import DDPG, DDPGConfig

torch.set_num_threads(1)
CFG = DDPGConfig(hidden=(16, 12), batch_size=8, warmup=8, buffer_size=50, seed=5)


def trained_agent() -> DDPG:
    agent = DDPG(3, 2, CFG)
    rng = np.random.default_rng(1)
    for _ in range(20):
        agent.observe(rng.normal(size=3), agent.act(rng.normal(size=3), True),
                      float(rng.normal()), rng.normal(size=3), bool(rng.random() < 0.1))
        agent.step()
    return agent


def test_checkpoint_round_trip_restores_everything(tmp_path):
    agent = trained_agent()
    path = save_checkpoint(tmp_path / "c.pt", {"agent": agent.state_dict(), "blob": b"\x00x",
                                                "loop": {"step": 20, "best": -np.inf}})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.pt"]      # no temporary left
    back = load_checkpoint(path)
    assert back["loop"] == {"step": 20, "best": -np.inf} and back["blob"] == b"\x00x"
    other = DDPG(3, 2, DDPGConfig(**{**CFG.to_dict(), "seed": 77}))
    other.load_state_dict(back["agent"])
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for (k, v), w in zip(getattr(agent, name).state_dict().items(),
                             getattr(other, name).state_dict().values(), strict=True):
            assert torch.equal(v, w), (name, k)
    assert len(other.buffer) == 20 and other.updates == agent.updates
    np.testing.assert_array_equal(other.noise.x, agent.noise.x)
    assert other.rng.bit_generator.state == agent.rng.bit_generator.state
    assert other.update() == agent.update()          # optimiser moments restored too


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "f.bin"
    atomic_write_bytes(p, b"old")
    atomic_write_bytes(p, b"new contents")
    assert p.read_bytes() == b"new contents"
    assert [q.name for q in tmp_path.iterdir()] == ["f.bin"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "foreign", "empty", "missing"])
def test_bad_checkpoints_are_refused_in_one_line(tmp_path, damage):
    path = save_checkpoint(tmp_path / "c.pt", {"agent": trained_agent().state_dict()})
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":
        path.write_bytes(raw[:-100] + bytes([raw[-100] ^ 0xFF]) + raw[-99:])
    elif damage == "foreign":
        torch.save({"a": 1}, path)
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        path.unlink()
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg


def test_checkpoint_with_wrong_header_payload_refused(tmp_path):
    import hashlib
    import io
    buf = io.BytesIO()
    torch.save({"version": 99}, buf)
    body = buf.getvalue()
    p = tmp_path / "c.pt"
    p.write_bytes(CHECKPOINT_MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    with pytest.raises(CheckpointError, match="version 99"):
        load_checkpoint(p)


def test_mismatched_sizes_refused():
    state = trained_agent().state_dict()
    check_compatible("c.pt", state, 3, 2, (16, 12))
    with pytest.raises(CheckpointError, match=r"obs_dim 3, act_dim 2, hidden \[16, 12\].*"
                                              r"obs_dim 6, act_dim 8, hidden \[500, 400\]"):
        check_compatible("c.pt", state, 6, 8, (500, 400))
    with pytest.raises(CheckpointError, match="hidden"):
        check_compatible("c.pt", state, 3, 2, (16, 16))


def test_policy_export_and_load(tmp_path):
    agent = trained_agent()
    path = export_policy(agent.actor, tmp_path / "p.pt", {"step": 20, "eval_reward": 1.5})
    assert path.stat().st_size < 20_000
    policy = load_policy(path)
    assert (policy.obs_dim, policy.act_dim, policy.hidden) == (3, 2, (16, 12))
    assert policy.metadata == {"step": 20, "eval_reward": 1.5}
    obs = np.random.default_rng(3).normal(size=(7, 3)).astype(np.float32) * 10
    with torch.no_grad():
        expected = agent.actor(torch.from_numpy(obs)).numpy()
    np.testing.assert_array_equal(policy(obs), expected)
    single = policy(obs[0])
    assert single.shape == (2,) and single.dtype == np.float32
    assert np.all(np.abs(policy(obs * 1e3)) <= 1.0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        policy(np.zeros(4))
    with pytest.raises(ValueError, match="non-finite"):
        policy(np.array([0.0, np.nan, 0.0]))


@pytest.mark.parametrize("damage", ["truncate", "foreign", "altered", "version", "missing",
                                    "nan", "shape"])
def test_bad_policy_files_refused(tmp_path, damage):
    path = export_policy(trained_agent().actor, tmp_path / "p.pt")
    blob = torch.load(path, weights_only=True)
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:300])
    elif damage == "foreign":
        torch.save(trained_agent().actor.state_dict(), path)       # a bare state_dict
    elif damage == "altered":
        blob["state_dict"]["net.0.weight"][0, 0] += 1.0
        torch.save(blob, path)
    elif damage == "version":
        blob["version"] = 7
        torch.save(blob, path)
    elif damage == "nan":
        from agent.checkpoint import _weights_digest
        blob["state_dict"]["net.0.bias"][0] = float("nan")
        blob["sha256"] = _weights_digest(blob["state_dict"])
        torch.save(blob, path)
    elif damage == "shape":
        blob["obs_dim"] = 4
        torch.save(blob, path)
    else:
        path.unlink()
    with pytest.raises(CheckpointError) as err:
        load_policy(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
