"""`xmorph evaluate --video`: episodes rendered offscreen from above, as MP4 (bundled ffmpeg) or GIF."""

from __future__ import annotations

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
import pytest

from xmorph.errors import XmorphError
from xmorph.rl.policy import RandomPolicy
from xmorph.video import record_video


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_a_video_has_a_frame_every_few_steps_of_each_episode(tmp_path, suffix):
    env = gym.make("xmorph/AntMaze-UMaze-v0", max_episode_steps=12)
    path = record_video(env, RandomPolicy(env.action_space, seed=0), tmp_path / f"ant{suffix}", episodes=2,
                        every=3, size=(96, 96), progress=False)
    frames = imageio.mimread(path)
    assert len(frames) == 2 * 4 and frames[0].shape[:2] == (96, 96)
    assert np.std(frames[0]) > 10  # a picture, not a blank frame


def test_a_video_needs_a_known_format(tmp_path):
    env = gym.make("xmorph/PointMaze-UMaze-v0")
    with pytest.raises(XmorphError, match="must end in .mp4 or .gif"):
        record_video(env, RandomPolicy(env.action_space, seed=0), tmp_path / "x.avi")


def test_evaluate_writes_the_video_it_is_asked_for(cli, tmp_path):
    code, out, err = cli("evaluate", "expert:point", "--episodes", "1", "--out", str(tmp_path / "eval"),
                         "--video", str(tmp_path / "point.gif"), "--video-every", "20")
    assert code == 0, err
    assert len(imageio.mimread(tmp_path / "point.gif")) > 2 and "point.gif" in out
    code, _, err = cli("evaluate", "expert:point", "--video", str(tmp_path / "x.avi"), "--out", str(tmp_path / "e2"))
    assert code == 2 and "must end in" in err and not (tmp_path / "e2").exists()
