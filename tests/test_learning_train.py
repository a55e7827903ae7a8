"""Training the Diffusion Policy: our schedule against diffusers' schedulers, a tiny model's
loss falling on a tiny generated dataset, resuming, and `bt-gasket train-policy`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("pyarrow")

from bt_gasket.cli import main  # noqa: E402
from bt_gasket.learning.dataset import DatasetWriter, Episode  # noqa: E402
from bt_gasket.learning.policies import load_policy  # noqa: E402
from bt_gasket.learning.schedule import Schedule  # noqa: E402
from bt_gasket.learning.train import TrainConfig, train  # noqa: E402

TINY = {"down_dims": (8, 16), "encoder_widths": (8, 8, 16), "batch_size": 16, "lr": 1e-2,
        "warmup": 2}


@pytest.fixture(autouse=True)
def one_thread() -> None:
    torch.set_num_threads(1)


def tiny_dataset(root: Path, episodes: int = 2, frames: int = 20) -> Path:
    """Episodes whose action is the next state: a smooth random walk of the tool."""
    rng = np.random.default_rng(0)
    writer = DatasetWriter(root, fps=10.0, image_size=16, task="t")
    for _ in range(episodes):
        state = np.cumsum(rng.normal(0, 0.01, (frames, 6)), axis=0).astype(np.float32)
        action = np.concatenate([state[1:, :5], state[-1:, :5]])
        writer.add(Episode(image=rng.integers(0, 256, (frames, 16, 16, 3), dtype=np.uint8),
                           state=state, environment_state=rng.normal(size=(frames, 20)).astype(
                               np.float32),
                           action=action, perturbed=rng.random(frames) < 0.2))
    return root


def test_schedule_agrees_with_diffusers() -> None:
    diffusers = pytest.importorskip("diffusers")
    ours = Schedule(100)
    ddpm = diffusers.DDPMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2",
                                   variance_type="fixed_small", clip_sample=True,
                                   prediction_type="epsilon")
    torch.testing.assert_close(ours.betas, ddpm.betas)
    assert float(ours.betas[0]) == pytest.approx(6.3e-4, rel=0.05)  # Chi et al.'s values
    x0, noise = torch.randn(4, 16, 5), torch.randn(4, 16, 5)
    k = torch.tensor([0, 10, 50, 99])
    torch.testing.assert_close(ours.add_noise(x0, noise, k), ddpm.add_noise(x0, noise, k))
    x, eps = torch.randn(2, 16, 5) * 2, torch.randn(2, 16, 5)
    for t in (99, 50, 1, 0):
        a = ddpm.step(eps, t, x, generator=torch.Generator().manual_seed(3)).prev_sample
        b = ours.ddpm_step(eps, t, x, generator=torch.Generator().manual_seed(3))
        torch.testing.assert_close(a, b)
    ddim = diffusers.DDIMScheduler(num_train_timesteps=100, beta_schedule="squaredcos_cap_v2",
                                   clip_sample=True, set_alpha_to_one=True, steps_offset=0,
                                   prediction_type="epsilon")
    ddim.set_timesteps(10)
    assert ours.timesteps(10) == ddim.timesteps.tolist() == list(range(90, -1, -10))
    for t in ddim.timesteps.tolist():
        torch.testing.assert_close(ours.ddim_step(eps, t, x, 10), ddim.step(eps, t, x).prev_sample)


def test_a_tiny_model_learns_and_its_saved_policy_predicts(tmp_path: Path) -> None:
    demos = tiny_dataset(tmp_path / "demos")
    report = train(demos, tmp_path / "policy", TrainConfig(steps=24, eval_every=6,
                                                            checkpoint_every=12, **TINY),
                   progress=False)
    log = [json.loads(line) for line in (tmp_path / "policy" / "train_log.jsonl").open()]
    assert [r["step"] for r in log] == [6, 12, 18, 24]
    assert log[-1]["train_loss"] < 0.9 * log[0]["train_loss"]
    assert all(r["val_loss"] is not None and np.isfinite(r["val_loss"]) for r in log)
    assert (tmp_path / "policy" / "loss.png").stat().st_size > 1000
    assert report["step"] == 24
    policy = load_policy(str(tmp_path / "policy"))
    assert (policy.n_obs_steps, policy.n_action_steps, policy.obs) == (2, 8, "image")
    obs = {"image": np.zeros((16, 16, 3), np.uint8), "state": np.zeros(6, np.float32),
           "env": np.zeros(20, np.float32)}
    actions = policy.predict([obs, obs])
    assert actions.shape == (16, 5) and np.isfinite(actions).all()


def test_resuming_reaches_the_weights_of_an_uninterrupted_run(tmp_path: Path) -> None:
    demos = tiny_dataset(tmp_path / "demos", episodes=1, frames=12)
    config = {"obs": "lowdim", "eval_every": 4, "checkpoint_every": 4, **TINY}
    train(demos, tmp_path / "whole", TrainConfig(steps=8, **config), progress=False)
    train(demos, tmp_path / "parts", TrainConfig(steps=8, **config), progress=False,
          stop_after=3)  # stops between checkpoints: the rerun goes on from step 3
    assert torch.load(tmp_path / "parts" / "checkpoint.pt", weights_only=False)["step"] == 3
    train(demos, tmp_path / "parts", TrainConfig(steps=8, **config), progress=False)
    whole = torch.load(tmp_path / "whole" / "checkpoint.pt", weights_only=False)["ema"]
    parts = torch.load(tmp_path / "parts" / "checkpoint.pt", weights_only=False)["ema"]
    for key in whole:
        torch.testing.assert_close(whole[key], parts[key])
    from bt_gasket.errors import ConfigError

    with pytest.raises(ConfigError, match="other settings"):
        train(demos, tmp_path / "parts", TrainConfig(steps=9, seed=1, **config), progress=False)


def test_train_policy_command_and_its_errors(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    demos = tiny_dataset(tmp_path / "demos", episodes=2, frames=10)
    out = tmp_path / "lowdim"
    assert main(["train-policy", str(demos), "-o", str(out), "--obs", "lowdim", "--steps", "3",
                 "--batch-size", "4", "--down-dims", "8,16", "--eval-every", "3",
                 "--quiet"]) == 0
    assert "trained 3 steps" in capsys.readouterr().out
    assert (out / "policy.pt").is_file() and (out / "loss.png").is_file()
    for argv, message in [
        (["--down-dims", "a,b"], "--down-dims"),
        (["--down-dims", "8,12"], "--down-dims"),  # GroupNorm's 8 groups need multiples of 8
        (["--encoder-widths", "8,16"], "--encoder-widths"),  # three stages
        (["--steps", "0"], "--steps"),
    ]:
        assert main(["train-policy", str(demos), "-o", str(out), *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1
    assert main(["train-policy", str(tmp_path / "none"), "-o", str(out)]) == 2
    assert "not a LeRobot dataset" in capsys.readouterr().err


def test_sampling_with_the_film_table_is_the_per_step_u_net() -> None:
    """DDIM with every block's FiLM computed once per call gives the actions of running the
    whole U-Net at each step (the cache changes the cost, not the result)."""
    from bt_gasket.learning.policy import DiffusionPolicy, PolicyConfig

    span = {"min": [-1.0] * 6, "max": [1.0] * 6}
    stats = {"observation.state": span, "observation.environment_state":
             {"min": [-1.0] * 20, "max": [1.0] * 20}, "action": {"min": [-2.0] * 5,
                                                                 "max": [2.0] * 5}}
    torch.manual_seed(0)
    model = DiffusionPolicy(PolicyConfig(obs="lowdim", down_dims=(8, 16)), stats).eval()
    for p in model.unet.parameters():  # untrained FiLM is near identity: make it matter
        p.data.normal_(0, 0.3)
    batch = {"state": torch.randn(3, 2, 6), "env": torch.randn(3, 2, 20)}
    fast = model.sample(batch, torch.Generator().manual_seed(5))
    x = torch.randn((3, 16, 5), generator=torch.Generator().manual_seed(5))
    cond = model.condition(batch)
    with torch.no_grad():
        for k in model.schedule.timesteps(10):
            eps = model.unet(x, torch.full((3,), k), cond)
            x = model.schedule.ddim_step(eps, k, x, 10)
    torch.testing.assert_close(fast, model.norm_action.inverse(x))
    assert float((fast[0] - fast[1]).abs().max()) > 1e-3  # rows see their own observations


def test_training_on_two_datasets_pools_their_stats(tmp_path: Path) -> None:
    a = tiny_dataset(tmp_path / "a", episodes=1, frames=10)
    rng = np.random.default_rng(1)
    writer = DatasetWriter(tmp_path / "b", fps=10.0, image_size=16, task="t")
    state = (5.0 + rng.normal(0, 0.01, (10, 6))).astype(np.float32)  # far from a's range
    writer.add(Episode(image=np.zeros((10, 16, 16, 3), np.uint8), state=state,
                       environment_state=np.zeros((10, 20), np.float32),
                       action=state[:, :5].copy(), perturbed=np.zeros(10, bool)), seed=7)
    out = tmp_path / "both"
    assert main(["train-policy", str(a), str(tmp_path / "b"), "-o", str(out), "--obs",
                 "lowdim", "--steps", "2", "--batch-size", "4", "--down-dims", "8,16",
                 "--quiet"]) == 0
    saved = torch.load(out / "policy.pt", weights_only=False)
    assert saved["episodes"] == 2 and saved["frames"] == 20
    assert [m["path"] for m in saved["manifest"]] == [str(a), str(tmp_path / "b")]
    assert saved["manifest"][1]["seeds"] == [7]
    assert min(saved["stats"]["action"]["max"]) > 4.9  # b's actions widen the range
    assert max(saved["stats"]["action"]["min"]) < 1.0  # and a's stay in it
    other_size = DatasetWriter(tmp_path / "c", fps=10.0, image_size=24, task="t")
    other_size.add(Episode(image=np.zeros((10, 24, 24, 3), np.uint8), state=state,
                         environment_state=np.zeros((10, 20), np.float32),
                         action=state[:, :5].copy(), perturbed=np.zeros(10, bool)))
    assert main(["train-policy", str(a), str(tmp_path / "c"), "-o", str(tmp_path / "x"),
                 "--quiet"]) == 2
