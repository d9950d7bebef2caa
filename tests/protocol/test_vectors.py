"""The shared golden vectors of proto/vectors/, decoded by the Python protocol module (the C++
server and the JavaScript client decode the same files in their own tests)."""
import json
import math

import numpy as np
import pytest

from conftest import ROOT
from frameless_client import protocol as p

VECTORS = ROOT / "proto" / "vectors"
ALL = json.loads((VECTORS / "vectors.json").read_text())["vectors"]


def of_kind(kind):
    return [v for v in ALL if v["kind"] == kind]


def expected_rgb(v):
    out = bytearray()
    for t in v["tiles"]:
        x0, y0, w, h = p.tile_rect(v["width"], v["height"], v["tile_size"], t)
        for y in range(y0, y0 + h):
            for x in range(x0, x0 + w):
                out += bytes(((x * 6) % 256, (y * 12) % 256, (40 + 70 * t) % 256))
    return bytes(out)


@pytest.mark.parametrize("v", of_kind("delta"), ids=lambda v: v["file"])
def test_01_deltas_decode_to_what_they_describe(v):
    d = p.decode_delta((VECTORS / v["file"]).read_bytes())
    for key in ("encoding", "sequence", "camera_sequence", "camera_client_time", "oldest_camera_sequence",
                "oldest_camera_client_time", "server_time_ms", "width",
                "height", "tile_size", "tiles"):
        assert getattr(d, key) == v[key], key
    # Its header alone (a client that applies the bytes later) says the same, and no more.
    header = p.decode_delta((VECTORS / v["file"]).read_bytes(), payload=False)
    for key in ("encoding", "sequence", "camera_sequence", "oldest_camera_sequence", "width", "height", "tile_size",
                "tiles"):
        assert getattr(header, key) == getattr(d, key), key
    assert header.rgb == b"" and header.geometry is None
    want = expected_rgb(v)
    assert len(d.rgb) == len(want) == v["rgb_bytes"]
    if v["exact"]:
        assert d.rgb == want
    else:
        error = np.abs(np.frombuffer(d.rgb, np.uint8).astype(int) - np.frombuffer(want, np.uint8).astype(int)).mean()
        assert error <= v["max_mean_error"], error
    assert (d.geometry is not None) == ("geometry" in v)
    if d.geometry is not None:
        g = v["geometry"]
        assert d.geometry.cameras.tolist() == g["cameras"]
        assert d.geometry.depth.tolist() == [math.inf if x is None else x for x in g["depth"]]
        assert d.geometry.camera_of.tolist() == g["camera_of"]


def test_02b_geometry_becomes_homogeneous_world_points():
    v = next(x for x in of_kind("delta") if x["file"] == "delta_geometry.bin")
    fb = p.Framebuffer(v["width"], v["height"])
    fb.apply(p.decode_delta((VECTORS / v["file"]).read_bytes()))
    c = np.array(v["geometry"]["cameras"][1], dtype=np.float64)
    direction = c[3:6] + 1.5 * c[6:9] + 0.5 * c[9:12]  # pixel (1, 0): camera 1, depth 1 + 1/4 as decoded
    depth = v["geometry"]["depth"][1]
    assert abs(depth - 1.25) <= 1.25 * 4.5 / 65535, depth
    assert np.allclose(fb.points[0, 1], [*(c[0:3] + depth * direction), 1.0], atol=1e-5), fb.points[0, 1]
    c0 = np.array(v["geometry"]["cameras"][0], dtype=np.float64)
    assert np.allclose(fb.points[0, 0], [*(c0[3:6] + 0.5 * c0[6:9] + 0.5 * c0[9:12]), 0.0]), "(0, 0) is the sky"
    assert not fb.points[0, 2].any(), "(2, 0) has no camera"
    assert not fb.points[16, 16].any(), "tile 4 was not in the delta"


def test_02_framebuffer_places_tiles(tmp_path):
    v = next(x for x in of_kind("delta") if x["file"] == "delta_raw.bin")
    fb = p.Framebuffer(v["width"], v["height"])
    assert fb.apply(p.decode_delta((VECTORS / v["file"]).read_bytes())) == v["rgb_bytes"] // 3
    # Tile 5 is the bottom-right one, cut to 8x4: its first pixel is at (32, 16).
    assert tuple(fb.pixels[16, 32]) == ((32 * 6) % 256, (16 * 12) % 256, (40 + 70 * 5) % 256)
    assert tuple(fb.pixels[16, 16]) == (0, 0, 0), "tile 4 was not in the delta"


@pytest.mark.parametrize("v", of_kind("bad_delta"), ids=lambda v: v["file"])
def test_03_bad_deltas_are_refused(v):
    with pytest.raises(p.ProtocolError):
        p.decode_delta((VECTORS / v["file"]).read_bytes())


@pytest.mark.parametrize("v", of_kind("server_message"), ids=lambda v: v["file"])
def test_04_server_messages_parse(v):
    assert p.parse_server_message((VECTORS / v["file"]).read_text())["type"] == v["type"]


def test_05_client_message_builders_match_the_vectors():
    camera = json.loads((VECTORS / "client_camera.json").read_text())
    built = json.loads(p.camera(camera["seq"], camera["time"], camera["eye"], camera["look_at"], camera["up"],
                                camera["fov"]))
    assert built == camera
    assert json.loads(p.ack(41)) == json.loads((VECTORS / "client_ack.json").read_text())
    with pytest.raises(p.ProtocolError):
        p.parse_server_message('{"type": "hello", "version": 1}')


def test_06_the_still_vector_decodes_to_its_metadata_and_png():
    v = of_kind("still")[0]
    still = p.decode_still((VECTORS / v["file"]).read_bytes())
    assert still.metadata == v["metadata"]
    assert len(still.png) == v["png_bytes"]
    from PIL import Image
    import io
    image = Image.open(io.BytesIO(still.png))
    assert image.size == (v["metadata"]["width"], v["metadata"]["height"])
    assert [list(px) for px in image.convert("RGB").getdata()] == v["pixels"]
    data = (VECTORS / v["file"]).read_bytes()
    assert p.is_still(data) and not p.is_still((VECTORS / "delta_raw.bin").read_bytes())
    for bad in (data[:6], data[:4] + b"\xff\xff\xff\x7f" + data[8:], data[:8] + b"[]" + data[10:],
                data[:-len(still.png)] + b"GIF89a"):
        with pytest.raises(p.ProtocolError):
            p.decode_still(bad)


def test_07_scene_and_still_builders_match_the_vectors():
    assert json.loads(p.scene("bouncing")) == json.loads((VECTORS / "client_scene.json").read_text())
    assert json.loads(p.still(16)) == json.loads((VECTORS / "client_still.json").read_text())
    assert json.loads(p.settings(isovalues=[0.42])) == json.loads(
        (VECTORS / "client_settings_isovalues.json").read_text())


@pytest.mark.parametrize("v", of_kind("handshake"), ids=lambda v: v["file"])
def test_08_a_refused_first_message_is_not_sent_again(v):
    """The Python clients stop on each close code the handshake vectors name as no retry, as
    PROTOCOL.md's close codes say (the live server's closes: tests/service)."""
    assert (v["close"] in p.REFUSALS) == (not v["retry"]), v
    assert v["close"] in (1003, 1007, 1008, 1009)
