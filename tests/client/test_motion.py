"""frameless-motion, the motion-quality benchmark: its measures on images with known answers,
and a short run through the real service (figures are not asserted: the machines are shared)."""
import json
import math
import subprocess

import numpy as np
import pytest

from conftest import BUILD, ROOT
from frameless_client import motion


def image(seed, h=24, w=32):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_01_rms_is_the_root_mean_square_over_every_8_bit_value():
    a = np.zeros((2, 2, 3), np.uint8)
    b = a.copy()
    b[0, 0, 0] = 12  # one value of twelve differs by 12
    assert motion.rms(a, b) == pytest.approx(math.sqrt(144 / 12))
    assert motion.rms(a, a) == 0.0


def test_02_the_lag_is_the_ideal_frame_that_matches_best():
    gold = np.stack([image(k) for k in range(20)])
    displayed = gold[12 - 3]  # shows what was ideal three ticks earlier
    assert motion.best_lag(displayed, gold, 12) == 3
    assert motion.best_lag(gold[12], gold, 12) == 0
    assert motion.best_lag(gold[0], gold, 2, max_lag=2) == 2  # the search stops at the first frame


def test_03_settle_time_is_the_first_tick_under_the_threshold():
    assert motion.settle_ticks([9.0, 4.0, 0.8, 2.0]) == 2
    assert motion.settle_ticks([0.5]) == 0
    assert motion.settle_ticks([3.0, 2.0]) is None


def test_04_paths_start_at_the_scene_camera_and_move_as_described():
    paths = motion.make_paths(3.0, ROOT / "scenes")
    orbit, pan = paths["orbit"], paths["pan"]
    assert orbit.camera(0.0)["eye"] == pytest.approx(motion.DEFAULT_CAMERA["eye"])
    look, eye0, eye1 = (np.array(v) for v in (orbit.base["look_at"], orbit.camera(0)["eye"], orbit.camera(1)["eye"]))
    a, b = (eye0 - look)[[0, 2]], (eye1 - look)[[0, 2]]  # about the up axis (y): the azimuth turns 90 degrees
    assert math.degrees(math.acos(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))) == pytest.approx(90.0)
    assert eye1[1] == pytest.approx(eye0[1])
    assert pan.camera(1.0)["look_at"] == pytest.approx(pan.camera(0.0)["look_at"])  # there and back
    assert pan.camera(0.5)["eye"] == pytest.approx(pan.camera(0.0)["eye"])  # the eye stays


def test_05_gold_frames_are_rendered_in_one_process(tmp_path):
    path = motion.make_paths(1.0, ROOT / "scenes")["orbit"]
    cameras = motion.tick_cameras(path, 4, 1, 0.0)
    gold = motion.render_gold(str(BUILD / "bin" / "frameless"), path, cameras, 40, 30, 2, tmp_path)
    assert gold.shape == (6, 30, 40, 3)
    assert motion.rms(gold[0], gold[4]) > 1.0 and motion.rms(gold[4], gold[5]) == 0.0


def test_06_bad_camera_paths_are_one_line_naming_the_place(tmp_path):
    bad = tmp_path / "path.json"
    bad.write_text(json.dumps({"cameras": [{"eye": [0, 0, 0], "look_at": [0, 0, 0], "fov": 40}]}))
    r = subprocess.run([str(BUILD / "bin" / "frameless"), "render", "--camera-path", str(bad), "-o",
                        str(tmp_path / "g.rgb")], capture_output=True, text=True)
    assert r.returncode == 2, r
    assert r.stderr.count("\n") == 1 and "/cameras/0" in r.stderr and "look_at" in r.stderr, r.stderr
    r = subprocess.run([str(BUILD / "bin" / "frameless"), "render", "--camera-path", str(bad), "-o",
                        str(tmp_path / "g.png")], capture_output=True, text=True)
    assert r.returncode == 2 and ".rgb" in r.stderr, r.stderr


def test_07_a_short_run_through_the_service_reports_every_figure(tmp_path):
    r = subprocess.run(
        [str(ROOT / ".venv" / "bin" / "frameless-motion"), "--server", str(BUILD / "bin" / "frameless"),
         "--paths", "orbit,rest", "--repeats", "1", "--seconds", "0.5", "--hold", "0.3", "--warmup", "0.2",
         "--width", "64", "--height", "48", "--variant", "noreproject:reproject=false",
         "--variant", "warp:client_warp=true,reproject=false",
         "--variant", "predict:client_warp=true,reproject=false,predict=true",
         "--variant", "live:client_warp=true,reproject=false,apply_live=true", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "motion.json").read_text())
    orbit = report["paths"]["orbit"]
    assert set(orbit["configurations"]) == {"frameless", "frameless+noreproject", "frameless+warp",
                                            "frameless+predict", "frameless+live", "sync", "sync+noreproject",
                                            "sync+warp", "sync+predict", "sync+live"}
    for figures in orbit["configurations"].values():
        assert figures["runs"] == 1 and figures["rms"]["p50"] >= 0 and figures["lag_ms"]["p50"] >= 0
        for key in ("deltas_per_s", "mb_per_s", "render_cpu_cores", "render_mpixels_per_s", "client_cpu_cores"):
            assert figures[key] >= 0, key
        assert figures["client_cpu_cores"] > 0, figures
    assert orbit["ratio_frameless_to_sync_p50"] > 0
    assert (tmp_path / "orbit-strip.png").stat().st_size > 0
    # A still camera over a still scene: the displayed frames are the ideal one exactly.
    rest = report["paths"]["rest"]["configurations"]["frameless"]
    assert rest["rms"]["p95"] == 0.0, rest
    assert "rest" in rest and rest["rest"]["deltas"] == [0], rest
    # A client warping to the camera its pixels were traced with shows them exactly too (sync
    # sends no geometry: the warp then shows the framebuffer as it is).
    for key in ("frameless+warp", "sync+warp", "frameless+predict", "frameless+live"):
        assert report["paths"]["rest"]["configurations"][key]["rms"]["p95"] == 0.0, key
    # Recorded for the replay, or applied as they came: both receive the stream.
    assert orbit["configurations"]["frameless+warp"]["deltas_per_s"] > 0
    assert orbit["configurations"]["frameless+live"]["deltas_per_s"] > 0
    # A predicting client sends its real camera once the motion stops: the picture settles on it.
    assert orbit["configurations"]["frameless+predict"]["settle_s"] is not None, orbit["configurations"]["frameless+predict"]


def test_08_a_variant_may_start_its_server_with_serve_options():
    name, settings = motion.parse_variant("fresh:serve.chunk-order=per-pass,serve.chunk-size=64,client_warp=true")
    assert name == "fresh" and settings == {"serve.chunk-order": "per-pass", "serve.chunk-size": 64, "client_warp": True}
    assert motion.serve_options(settings) == ["--chunk-order", "per-pass", "--chunk-size", "64"]
    _, flags = motion.parse_variant("coarse:serve.coarse-while-moving=true,serve.other=false")
    assert motion.serve_options(flags) == ["--coarse-while-moving"], "true is a flag, false leaves it out"
    with pytest.raises(ValueError):
        motion.parse_variant("bad:alpha=half")  # a client setting must be JSON


def test_09_a_run_through_an_emulated_link_reports_it(tmp_path):
    """--link puts the client behind frameless_client/link.py: the run completes, the report
    names the link and the encoding, and a still view still ends exactly on the ideal frame."""
    r = subprocess.run(
        [str(ROOT / ".venv" / "bin" / "frameless-motion"), "--server", str(BUILD / "bin" / "frameless"),
         "--paths", "orbit,rest", "--modes", "frameless", "--repeats", "1", "--seconds", "0.5", "--hold", "0.5",
         "--warmup", "0.3", "--width", "64", "--height", "48", "--link", "20/5/50", "--encoding", "zstd",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "motion.json").read_text())
    assert report["link"]["rtt_ms"] == 50 and report["encoding"] == "zstd", report
    orbit = report["paths"]["orbit"]["configurations"]["frameless"]
    assert orbit["deltas_per_s"] > 0 and orbit["lag_ms"]["p50"] >= 0, orbit
    assert report["paths"]["rest"]["configurations"]["frameless"]["rms"]["p95"] == 0.0
    bad = subprocess.run([str(ROOT / ".venv" / "bin" / "frameless-motion"), "--link", "fast"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "DOWN/UP/RTT" in bad.stderr, bad.stderr
