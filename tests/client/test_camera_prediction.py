"""Camera prediction (camera_prediction.py) against the cases the page's module is tested on too
(proto/vectors/camera_prediction.json), and in the motion benchmark's client."""
import json
from pathlib import Path

import pytest

from frameless_client import camera_prediction

CASES = json.loads((Path(__file__).resolve().parents[2] / "proto" / "vectors" / "camera_prediction.json").read_text())["cases"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_prediction_cases(case):
    lead = camera_prediction.sample_age_s(case["latencies_ms"], case["oldest_ages_ms"])
    assert lead == pytest.approx(case["lead_s"], abs=1e-9), "the lead"
    p = camera_prediction.CameraPredictor()
    for o in case["observed"]:
        p.observe(o["t"], {k: o[k] for k in ("eye", "look_at", "up", "fov")})
    got = p.predict(lead)
    want = case["predicted"]
    if want is None:
        assert got is None
        return
    for k in ("eye", "look_at", "up"):
        assert got[k] == pytest.approx(want[k], abs=1e-9), k
    assert got["fov"] == want["fov"]


def test_reset_forgets_the_motion():
    p = camera_prediction.CameraPredictor()
    p.observe(1.0, {"eye": [0, 0, 0], "look_at": [0, 0, -1], "up": [0, 1, 0], "fov": 40})
    p.observe(1.016, {"eye": [1, 0, 0], "look_at": [1, 0, -1], "up": [0, 1, 0], "fov": 40})
    assert p.predict(0.05)["eye"][0] > 1
    p.reset()
    assert p.predict(0.05) is None
    p.observe(1.03, {"eye": [5, 0, 0], "look_at": [5, 0, -1], "up": [0, 1, 0], "fov": 40})
    assert p.predict(0.05)["eye"] == [5, 0, 0], "a camera after a reset is not extrapolated from the one before"
    observed = {"eye": [5, 0, 0], "look_at": [5, 0, -1], "up": [0, 1, 0], "fov": 40}
    p.observe(1.04, observed)
    p.predict(0.05)["eye"][0] = 99
    assert observed["eye"][0] == 5 and p.predict(0.0)["eye"][0] == 5, "predictions are copies"
