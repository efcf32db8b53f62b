"""The PPO actor cache: a deterministic agent loaded from the cache is the agent loaded from its
stable-baselines3 files (the same layers, statistics and actions to the bit), without importing
stable-baselines3; a damaged or foreign entry is ignored."""

import subprocess
import sys

import numpy as np
import pytest

from agents.policies import ppo as P

RUN = "agents/pretrained/ppo_rate_residual_v1_lagrangian_stack4"


def _same(a, b):
    assert len(a._layers) == len(b._layers)
    for la, lb in zip(a._layers, b._layers, strict=True):
        assert la[0] == lb[0]
        for x, y in zip(la[1:], lb[1:], strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y)
    for name in ("mean", "var"):
        x, y = getattr(a._obs_rms, name), getattr(b._obs_rms, name)
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert (a._clip_obs, a._eps, a._norm, a.n_stack, a._obs_dim) == (b._clip_obs, b._eps, b._norm, b.n_stack, b._obs_dim)
    assert np.array_equal(a._low, b._low) and np.array_equal(a._high, b._high) and a._low.dtype == b._low.dtype


def test_cached_actor_is_the_agent(tmp_path, monkeypatch):
    monkeypatch.setattr("tether_env.physics._jit.kernel_cache_dir", lambda: tmp_path)
    fresh = P.PPOPolicy(RUN)  # reads the files, writes the entry
    entries = list((tmp_path / "ppo_actors").glob("*.npz"))
    assert len(entries) == 1 and fresh._model is not None
    cached = P.PPOPolicy(RUN)
    assert cached._model is None  # never loaded stable-baselines3's model
    _same(fresh, cached)
    frames = cached.normalise((np.random.default_rng(1).normal(size=(40, cached._obs_dim)) * 3).astype(np.float32))
    assert np.array_equal(frames, fresh.normalise((np.random.default_rng(1).normal(size=(40, cached._obs_dim)) * 3)
                                                  .astype(np.float32)))
    obs = np.tile(frames, (1, cached.n_stack))
    assert np.array_equal(cached.actions(obs), fresh.actions(obs))
    np.testing.assert_allclose(cached.predict_sb3(obs), fresh.predict_sb3(obs), rtol=0, atol=0)  # loads on use
    assert cached._model is not None
    # a damaged entry is ignored (and rewritten): not a zip, truncated, empty, a flipped byte
    good = entries[0].read_bytes()
    for bad in (b"not a zip", good[: len(good) // 2], b"", good[:200] + bytes([good[200] ^ 0xFF]) + good[201:]):
        entries[0].write_bytes(bad)
        again = P.PPOPolicy(RUN)
        assert again._model is not None
        _same(fresh, again)
        assert entries[0].read_bytes() == good
    # sampling never uses the cache
    assert P.PPOPolicy(RUN, deterministic=False)._layers is None


@pytest.mark.slow
def test_cached_actor_flies_without_stable_baselines3():
    code = ("import sys; from agents.policies.ppo import PPOPolicy; p = PPOPolicy(%r); "
            "import numpy as np; p.actions(np.zeros((1, p._obs_dim * p.n_stack), dtype=np.float32)); "
            "print('stable_baselines3' in sys.modules, 'torch' in sys.modules)") % RUN
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # fills the cache if needed
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.split()
    assert out == ["False", "False"]
