"""The GIF renderer: a real tiny animation, pickup inference, and one-line CLI errors."""

import numpy as np
import pytest
from PIL import Image

from opiga_ti import SimConfig, simulate
from opiga_ti.core.cli import run_cli
from opiga_ti.core.errors import ConfigError
from opiga_ti.tools.render import main, n_frames, object_gone_frames, render_trial

TINY = SimConfig(env="rn", algorithm="crw", n_robots=3, n_trials=1, duration_s=3.0, seed=0)


@pytest.mark.slow
def test_render_trial_writes_animated_nonblank_gif(tmp_path):
    out = render_trial(TINY, tmp_path / "sub" / "tiny.gif", fps=10, progress=False, every=5)
    assert out.exists()
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == n_frames(TINY.n_steps, 5) > 1
        for i in (0, im.n_frames - 1):
            im.seek(i)
            assert np.asarray(im.convert("RGB"), dtype=float).std() > 0


def test_objects_disappear_at_the_frame_after_their_pickup():
    cfg = TINY.replace(n_robots=10, duration_s=10.0, trace_every=5)
    res = simulate(cfg)
    steps_ = np.sort(res.trace.step.unique())
    picked = res.objects.sort_values("object")["picked_step"].to_numpy()
    gone = object_gone_frames(steps_, picked)
    taken = int(res.trials.objects_taken.iloc[0])
    assert taken > 0  # the checks below must mean something
    assert (gone < len(steps_)).sum() == taken
    for g, p in zip(gone, picked, strict=True):
        if p >= 0:
            assert steps_[g] > p and (g == 0 or steps_[g - 1] <= p)


@pytest.mark.parametrize(
    "argv",
    [["--fps", "0"], ["--robots", "0"], ["--duration", "-1"], ["--env", "moon"], ["--every", "0"]],
)
def test_cli_bad_input_is_one_line_exit_2(argv, capsys, tmp_path):
    assert run_cli(main, argv + ["--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert not (tmp_path / "x.gif").exists()


def test_too_many_frames_is_refused():
    with pytest.raises(ConfigError, match="--trace-every"):
        render_trial(TINY, "unused.gif", every=1, max_frames=10)


@pytest.mark.slow
def test_cars_and_nests_are_drawn_and_move(tmp_path):
    """The GIF of a city with cars and several nests: cars (their colour) in every frame,
    in other places in the last frame than in the first."""
    from opiga_ti.tools.render import CAR_COLOUR
    from opiga_ti.world.layouts import LayoutSpec

    spec = LayoutSpec(side_m=4.0, cars=6, nests_per_side=2, street_width_m=0.6)
    cfg = TINY.replace(env="urban", duration_s=6.0, layout=spec)
    out = render_trial(cfg, tmp_path / "cars.gif", progress=False, every=45)
    car = np.array([int(CAR_COLOUR[k : k + 2], 16) for k in (1, 3, 5)], dtype=float)
    masks = []
    with Image.open(out) as im:
        for i in (0, im.n_frames - 1):
            im.seek(i)
            rgb = np.asarray(im.convert("RGB"), dtype=float)
            masks.append(np.abs(rgb - car).sum(axis=-1) < 30)
    assert all(m.sum() > 50 for m in masks)
    assert (masks[0] != masks[1]).sum() > 20
