"""``+experiment=animate`` seen in a real headless Chromium: the saved animation.html and the live meshcat view.

The browser is Debian's ``chromium`` (``.ci/install-browser``), driven by Playwright with
``executable_path`` (no browser download). It loads the page, pauses the clip, seeks to
times before the declaration, after it and after the fall, takes screenshots and reads
the robot's colour from the pixels: its own colours (blue legs) before the
declaration, amber after it, red after the fall. The live view's server listens on
127.0.0.1 and is ended by Enter on the job's stdin. A missing browser fails the test.
The errors of the job (missing model, unknown trajectory, other features, no free
port) are checked in-process.
"""

from __future__ import annotations

import json
import re
import shutil
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import run_app
from omegaconf import OmegaConf
from PIL import Image

from falldet.errors import ConfigError, DatasetError
from falldet.experiments.runs.animate import run_animate
from falldet.viz.screenshot import CHROMIUM, capture, chromium_page, side_by_side

PUSH = ("fault.magnitude=750", "fault.onset=2.5", "sim.t_final=5.0")


@contextmanager
def chromium(width: int = 800, height: int = 600):
    """A headless Chromium page; a missing browser fails the test (never a silent skip)."""
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} not found: install it with .ci/install-browser (apt-get install chromium)")
    with chromium_page(width, height) as page:
        yield page


def screenshots(page, url: str, times: dict[str, float], out: Path) -> dict[str, np.ndarray]:
    """One screenshot per named clip time, as RGB arrays."""
    paths = capture(page, url, list(times.values()), out)
    return {name: np.asarray(Image.open(path).convert("RGB")).astype(int)
            for name, path in zip(times, paths, strict=True)}


def colour_counts(image: np.ndarray) -> dict[str, int]:
    """Pixels of the robot's own blue (legs), of the amber tint and of the red tint; the background is grey."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return {
        "robot": int(((image.max(axis=2) - image.min(axis=2)) > 60).sum()),  # saturated: not background or ground
        "blue": int(((b > r + 60) & (b > g + 20)).sum()),
        "amber": int(((r > 170) & (g > 110) & (b < 90) & (r - g < 110)).sum()),
        "red": int(((r > 120) & (g < 60) & (b < 60)).sum()),
    }


def assert_colours(images: dict[str, np.ndarray]) -> None:
    counts = {name: colour_counts(image) for name, image in images.items()}
    for name, c in counts.items():
        assert c["robot"] > 1500, f"{name}: robot not drawn ({c})"
    before, declared, fallen = counts["before"], counts["declared"], counts["fallen"]
    assert before["blue"] > 300 and before["red"] < 50, before  # its own colours
    assert declared["blue"] < 30 and declared["amber"] > before["amber"] + 1000, (before, declared)
    assert fallen["red"] > 1000 and fallen["amber"] < 100 and fallen["blue"] < 30, fallen


def parse_times(stdout: str) -> tuple[float, float, float]:
    declared = float(re.search(r"^declared: ([\d.]+) s", stdout, re.MULTILINE).group(1))
    fell = float(re.search(r"^fell: ([\d.]+) s", stdout, re.MULTILINE).group(1))
    lead = float(re.search(r"^lead time: ([\d.]+) s", stdout, re.MULTILINE).group(1))
    return declared, fell, lead


def clip_times(declared: float, fell: float) -> dict[str, float]:
    return {"before": declared - 0.3, "declared": 0.5 * (declared + fell), "fallen": fell + 0.5}


def animate_declared(tmp_path: Path, model: Path, detector: str):
    """``+experiment=animate`` of the falling PUSH with a run's saved detector: its stdout and times, checked
    (declared after the push, before the fall, the lead their difference)."""
    result = run_app(tmp_path, "+experiment=animate", *PUSH, f"animate.model={model}",
                     f"animate.detector={detector}", timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    declared, fell, lead = parse_times(result.stdout)
    assert 2.5 <= declared < fell and lead == pytest.approx(fell - declared, abs=2e-3)
    return result, declared, fell


def test_saved_animation_plays_offline_in_chromium(small_run, tmp_path) -> None:
    result, declared, fell = animate_declared(tmp_path, small_run["dir"], "svm")
    html = Path(re.search(r"^animation: (.+)$", result.stdout, re.MULTILINE).group(1))
    text = html.read_text()
    assert "<script src" not in text and "http://" not in text.replace("http://www.w3.org", "")  # self-contained
    with chromium() as page:
        requests: list[str] = []
        page.on("request", lambda r: requests.append(r.url))
        page.route(re.compile(r"^https?://"), lambda route: route.abort())  # no network: it must play offline
        images = screenshots(page, html.as_uri(), clip_times(declared, fell), tmp_path)
    assert not [u for u in requests if u.startswith(("http:", "https:"))], requests
    assert_colours(images)
    strip = side_by_side(sorted(tmp_path.glob("frame_*.png")), tmp_path / "strip.png", crop=(60, 60, 660, 480))
    assert Image.open(strip).size == (3 * 600, 420)


def test_live_view_in_chromium_until_enter(small_run, tmp_path) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "falldet.run", "+experiment=animate", *PUSH, f"animate.model={small_run['dir']}",
         "viz.live=true", "viz.html=false", "viz.hold_s=120"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines, url = [], None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if line.startswith("live view: "):
                url = line.removeprefix("live view: ").strip()
        assert url and url.startswith("http://127.0.0.1:"), "".join(lines) + process.stderr.read()
        declared, fell, _ = parse_times("".join(lines))
        with chromium() as page:
            images = screenshots(page, url, clip_times(declared, fell), tmp_path)
        assert_colours(images)
        process.stdin.write("\n")
        process.stdin.flush()
        assert process.wait(timeout=30) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)
    port = int(url.rsplit(":", 1)[1].split("/")[0])
    with socket.socket() as s:  # the server process was ended: nothing listens there any more
        assert s.connect_ex(("127.0.0.1", port)) != 0


# --------------------------------------------------------------------------- errors
def animate_config(run_config, *overrides: str):
    return run_config("+experiment=animate", "viz.html=false", *PUSH, *overrides)


def test_missing_model_path_is_a_clear_error(run_config, tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"animate.model=.*nowhere: no such directory"):
        run_animate(animate_config(run_config, f"animate.model={tmp_path / 'nowhere'}"), tmp_path / "run", "")
    with pytest.raises(ConfigError, match=r"not an experiment run directory"):
        run_animate(animate_config(run_config, f"animate.model={tmp_path}"), tmp_path / "run", "")


def test_missing_fold_is_a_clear_error(run_config, small_run, tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"no model svm_fold7.skops .*saved: \[.*'svm_fold1'"):
        run_animate(animate_config(run_config, f"animate.model={small_run['dir']}", "animate.fold=7"),
                    tmp_path / "run", "")


def test_trajectory_not_in_the_data_set_is_a_clear_error(run_config, tmp_path) -> None:
    cfg = animate_config(run_config, "animate.trajectory_id=99")
    with pytest.raises(DatasetError, match=r"animate.trajectory_id=99 is not in the data set .*ids 0 to 3"):
        run_animate(cfg, tmp_path / "run", "")


def test_model_trained_on_other_features_is_a_clear_error(run_config, small_run, tmp_path) -> None:
    cfg = animate_config(run_config, f"animate.model={small_run['dir']}", "features.names=[p_com_x,v_com_x]")
    with pytest.raises(ConfigError, match=r"trained on features \['L_cop_minus_L_com'.*not features.names=\['p_com_x'"):
        run_animate(cfg, tmp_path / "run", "")
    # A run directory whose model card records a window that disagrees with its model's width.
    fake = tmp_path / "fake_run"
    shutil.copytree(small_run["dir"], fake)
    card = fake / "models" / "svm_fold1.card.json"
    card.write_text(json.dumps(json.loads(card.read_text()) | {"n_window": 5}))
    cfg = animate_config(run_config, f"animate.model={fake}", "features.n_window=5")
    with pytest.raises(ConfigError, match=r"fitted on 70 columns, not n_window \* features = 5 \* 7"):
        run_animate(cfg, tmp_path / "run", "")


def test_no_free_port_is_a_clear_error(run_config, tmp_path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        cfg = animate_config(run_config, "viz.live=true", "viz.hold_s=0", f"viz.port={port}")
        with pytest.raises(ConfigError, match=rf"viz.port={port}: no free port, 127.0.0.1:{port} is in use"):
            run_animate(cfg, tmp_path / "run", "")


def test_the_fall_alone_without_a_model(run_config, tmp_path) -> None:
    """No model: the fall is shown, nothing is declared, animation.html is written; the server is gone after."""
    cfg = run_config("+experiment=animate", *PUSH)
    rec = run_animate(cfg, tmp_path / "run", "")
    assert np.isfinite(rec.t_fall) and np.isnan(rec.t_declare) and np.isnan(rec.decision).all()
    assert (tmp_path / "run" / "animation.html").stat().st_size > 100_000


def test_a_data_set_trajectory_is_simulated_again_as_recorded(run_config, tmp_path) -> None:
    """``animate.trajectory_id``: the data set's fault and pre-push, the very samples it stored."""
    from falldet.data.generate import generate_dataset
    from falldet.data.store import read_dataset
    from falldet.schema import Q_NAMES

    cfg = animate_config(run_config, "animate.trajectory_id=1")
    rec = run_animate(cfg, tmp_path / "run", "")
    trajectories, samples = read_dataset(generate_dataset(cfg.scenario(), cfg.dataset, progress=False))
    stored = samples[samples.trajectory_id == 1]
    np.testing.assert_array_equal(rec.q, stored[list(Q_NAMES)].to_numpy())
    np.testing.assert_array_equal(rec.push_x, stored["f_ext_x"].to_numpy())
    row = trajectories.set_index("trajectory_id").loc[1]
    assert (np.isfinite(rec.t_fall) and rec.t_fall == row.t_fall) or (not row.fell and np.isnan(rec.t_fall))


@pytest.mark.parametrize("name", ["talos", "g1", "icub", "romeo"])
def test_a_reduced_robot_is_drawn_standing_and_then_fallen(run_config, tmp_path, name: str) -> None:
    """``+experiment=animate robot=NAME``: the reduced robot's own geometry, in its colours while it stands
    and red once it has fallen (a push of 0.6 of its weight fells each one)."""
    from falldet.robots.model import Robot
    from falldet.robots.packaged import packaged_urdf

    weight = Robot.from_urdf(packaged_urdf(name)).mass * 9.81
    cfg = run_config("+experiment=animate", f"robot={name}", f"fault.magnitude={0.6 * weight:.1f}",
                     "fault.onset=2.0", "sim.t_final=5.0")
    rec = run_animate(cfg, tmp_path / "run", "")
    assert np.isfinite(rec.t_fall) and rec.t_fall < 5.0
    with chromium() as page:
        images = screenshots(page, (tmp_path / "run" / "animation.html").as_uri(),
                             {"standing": 1.0, "fallen": rec.t_fall + 0.3}, tmp_path / "shots")
    standing, fallen = colour_counts(images["standing"]), colour_counts(images["fallen"])
    assert standing["robot"] > 1000 and standing["blue"] > 200 and standing["red"] < 50, standing  # iCub: 1978, 473
    assert fallen["red"] > 1000 and fallen["blue"] < 30, fallen  # iCub: 1902 red


def countdown_pixels(image: np.ndarray) -> tuple[int, int]:
    """Pixels of the countdown's magenta bar, and dark text pixels where its label is drawn (under the gauge)."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    magenta = int(((r > 150) & (b > 150) & (g < 80)).sum())
    text = int((image[243:275, 120:290].max(axis=2) < 80).sum())
    return magenta, text


def test_the_predicted_time_to_fall_counts_down_beside_the_decision_bar(ttf_run, tmp_path) -> None:
    """A run with ``eval.ttf=true``: the view shows a countdown (a magenta bar and 'falls in X s'), absent before the
    detector's first window, shrinking as the fall approaches."""
    result = run_app(tmp_path, "+experiment=animate", *PUSH, f"animate.model={ttf_run['dir']}",
                     "animate.detector=svm", timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    declared, fell, _ = parse_times(result.stdout)
    predicted = float(re.search(r"^predicted time to fall at the declaration: ([\d.]+) s", result.stdout,
                                re.MULTILINE).group(1))
    assert 0 < predicted <= OmegaConf.load(ttf_run["dir"] / ".hydra" / "config.yaml").ttf.horizon
    html = Path(re.search(r"^animation: (.+)$", result.stdout, re.MULTILINE).group(1))
    with chromium() as page:  # between samples: a label switches exactly at a sample time
        images = screenshots(page, html.as_uri(), {"start": 1.015, "declared": declared + 0.015,
                                                   "late": fell - 0.285}, tmp_path)
    (start_bar, start_text), (bar, text), (late_bar, late_text) = (countdown_pixels(images[k])
                                                                   for k in ("start", "declared", "late"))
    assert start_bar < 10 and start_text < 10, (start_bar, start_text)  # no window yet: no countdown
    assert bar > 200 and text > 100, (bar, text)
    assert 0 < late_bar < bar and late_text > 100, (late_bar, bar, late_text)


def test_the_countdown_is_shown_only_once_declared() -> None:
    """A regressor's numbers from the push on (as a caller may pass them): the view shows "falls in X s" only from the
    declaration on, and none at all on a push that is never declared."""
    from dataclasses import replace

    from falldet.viz.meshcat_view import FallAnimation, Recording

    t = np.arange(0.0, 3.0, 0.03)
    ttf = np.where(t >= 1.0, 3.0 - t, np.nan)  # a number from the first window on, declared or not
    rec = Recording(t=t, q=np.zeros((t.size, 6)), push_x=np.zeros(t.size), decision=np.zeros(t.size),
                    t_declare=float(t[60]), t_fall=2.9, q_end=np.zeros(6), ttf=ttf)
    shown = FallAnimation.countdown(rec)
    assert np.isnan(shown[:60]).all() and np.array_equal(shown[60:], ttf[60:])
    assert FallAnimation._countdown_labels(rec) == sorted({int(round(v * 10)) for v in ttf[60:]})
    never = replace(rec, t_declare=float("nan"), t_fall=float("nan"))
    assert np.isnan(FallAnimation.countdown(never)).all() and FallAnimation._countdown_labels(never) == []
    assert FallAnimation.countdown(replace(rec, ttf=None)) is None


def test_a_model_based_rule_animates_like_a_learned_detector(rules_run, tmp_path) -> None:
    """The capture-point rule of a run, in the loop on a falling push, declares before the fall."""
    animate_declared(tmp_path, rules_run["dir"], "capture_point")


def test_a_whole_robot_falls_in_its_meshes_with_the_push_and_the_predicted_direction(whole_run, tmp_path) -> None:
    """``+experiment=animate robot=g1_3d`` with the whole study's SVM: the G1's meshes in their colours while it
    stands, the green push arrow from its left while pushed, amber once declared with the blue arrow of the predicted
    fall direction, red once fallen; the printed lead is the fall less the declaration."""
    result = run_app(tmp_path, "+experiment=animate", "robot=g1_3d", f"animate.model={whole_run['dir']}",
                     "fault.magnitude=160", "fault.direction=90", "fault.onset=2.5", "sim.t_final=6.0",
                     timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    declared, fell, lead = parse_times(result.stdout)
    assert 2.5 <= declared < fell and lead == pytest.approx(fell - declared, abs=2e-3)
    predicted = float(re.search(r"^predicted fall direction: ([\d.]+) deg", result.stdout, re.MULTILINE).group(1))
    assert abs((predicted - 90.0 + 180.0) % 360.0 - 180.0) < 60.0  # toward the push's side
    html = Path(re.search(r"^animation: (.+)$", result.stdout, re.MULTILINE).group(1))
    with chromium() as page:
        images = screenshots(page, html.as_uri(), {"pushed": 2.53, "before": declared - 0.2,
                                                   "declared": 0.5 * (declared + fell), "fallen": fell + 0.5},
                             tmp_path)
    counts = {name: colour_counts(image) for name, image in images.items()}
    pushed = images["pushed"]
    green = int(((pushed[..., 1] > pushed[..., 0] + 60) & (pushed[..., 1] > pushed[..., 2] + 60)).sum())
    assert green > 300, green  # the push arrow
    blue_arrow = {name: int(((image[..., 2] > 180) & (image[..., 0] < 90) & (image[..., 1] < 120)).sum())
                  for name, image in images.items()}
    assert blue_arrow["before"] < 50 < blue_arrow["declared"], blue_arrow  # the predicted direction, once declared
    assert counts["before"]["red"] < 50 and counts["before"]["amber"] < 200, counts["before"]
    assert counts["declared"]["amber"] > 1000 and counts["declared"]["red"] < 50, counts["declared"]
    assert counts["fallen"]["red"] > 1000 and counts["fallen"]["amber"] < 100, counts["fallen"]
