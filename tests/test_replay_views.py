"""replay.html shows the robot: rendered in headless Chromium at the first and the last
frame, the robot (the pixels that change when its Meshcat path is hidden) fills a sensible
share of the frame and lies wholly inside it.

Needs Debian's ``chromium`` (installed by .ci/run). Without it the test is skipped, except
in CI (``CI=true``), where a missing browser is a failure.
"""
import io
import os

import numpy as np
import pytest

from seiko_drake.run import run_scenario
from seiko_drake.scenario import load_scenario

from meshcat_browser import Browser, find_chromium, open_replay, set_visible, show_time
from test_scenario_cli import ROOT

ROBOT_PATH = "/drake/visual/talos"


@pytest.fixture(scope="module")
def chromium():
    exe = find_chromium()
    if exe is None:
        message = "headless Chromium (apt-get install chromium) is needed to render replay.html"
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: {message}")
        pytest.skip(message)
    return exe


def _image(png: bytes) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _robot_mask(browser, t: float) -> np.ndarray:
    """Pixels that differ between the frame at time t with and without the robot."""
    show_time(browser, t)
    set_visible(browser, ROBOT_PATH, True)
    with_robot = _image(browser.screenshot())
    set_visible(browser, ROBOT_PATH, False)
    without = _image(browser.screenshot())
    set_visible(browser, ROBOT_PATH, True)
    return np.abs(with_robot - without).sum(axis=2) > 24


@pytest.mark.slow
@pytest.mark.parametrize("name", ["wall_push", "contact_switch"])
def test_replay_shows_the_whole_robot_at_the_first_and_last_frame(name, chromium, tmp_path):
    out = tmp_path / name
    run_scenario(load_scenario(ROOT / "diagrams" / f"{name}.yaml"), record_dir=out,
                 progress=False, duration_s=1.0)
    page = (out / "replay.html").read_text()
    assert f"<title>{name}</title>" in page
    with Browser(chromium, size=(1280, 800)) as browser:
        duration = open_replay(browser, out / "replay.html")
        assert duration == pytest.approx(1.0, abs=0.05)
        node = "viewer.scene_tree" + "".join(f".children[{p!r}]"
                                              for p in ROBOT_PATH.split("/")[1:])
        assert browser.js(f"{node} !== undefined")   # the robot is where we hide it
        for t in (0.0, duration):
            mask = _robot_mask(browser, t)
            h, w = mask.shape
            share = mask.mean()
            assert 0.025 < share < 0.5, f"t = {t}: the robot covers {share:.1%} of the frame"
            rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
            top, bottom, left, right = rows[0], rows[-1], cols[0], cols[-1]
            # Tall in the frame (a ~1.8 m robot framed for ~2.3 m) and not cut by an edge.
            assert (bottom - top) > 0.45 * h, f"t = {t}: robot only {bottom - top} px tall"
            assert top > 2 and bottom < h - 3 and left > 2 and right < w - 3, \
                f"t = {t}: the robot touches the frame's edge ({top}, {bottom}, {left}, {right})"
            # Aimed at the pelvis: the robot's box straddles the middle of the frame.
            assert left < w / 2 < right and top < h / 2 < bottom
