"""`frameless render` end to end: images written in each format, every shipped scene renders,
and every kind of bad input gives exit code 2 and one line naming file, JSON path and problem."""
import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT

SCENES = sorted((ROOT / "scenes").glob("*.json"))
# The paper's scenes at full scale (tens of millions of primitives); the tests load them small.
FULL_SCALE = sorted((ROOT / "scenes" / "full-scale").glob("*.json"))

MINIMAL = {
    "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "materials": {"m": {"type": "diffuse"}},
    "lights": [{"type": "point", "position": [2, 3, 4]}],
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}],
}


def write_scene(tmp_path, scene, name="scene.json"):
    path = tmp_path / name
    path.write_text(scene if isinstance(scene, str) else json.dumps(scene))
    return path


def test_01_default_scene_renders_to_png(run_frameless, tmp_path):
    out = tmp_path / "out.png"
    r = run_frameless("render", "-o", out, "--width", 64, "--height", 48)
    assert r.returncode == 0, r.stderr
    image = np.asarray(Image.open(out))
    assert image.shape == (48, 64, 3)
    assert image.std() > 10, "the default scene is not a flat image"
    assert "rendered \"default\"" in r.stdout


@pytest.mark.parametrize("extension", ["png", "jpg", "exr", "tif"])
def test_02_format_follows_the_extension(run_frameless, tmp_path, extension):
    out = tmp_path / f"out.{extension}"
    r = run_frameless("render", "-o", out, "--width", 32, "--height", 24)
    assert r.returncode == 0, r.stderr
    magic = out.read_bytes()[:4]
    magic = magic[:3] if extension == "jpg" else magic
    expected = {"png": b"\x89PNG", "jpg": b"\xff\xd8\xff", "exr": b"\x76\x2f\x31\x01", "tif": b"II*\x00"}
    assert magic == expected[extension], magic


@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_03_every_shipped_scene_renders(run_frameless, tmp_path, scene):
    if "shared/data/" in scene.read_text() and not (ROOT.parent / "shared" / "data").is_dir():
        pytest.skip(f"{scene.name} needs ../shared/data, which is absent")
    out = tmp_path / "out.png"
    r = run_frameless("render", scene, "-o", out, "--width", 48, "--height", 36)
    assert r.returncode == 0, r.stderr
    assert np.asarray(Image.open(out)).std() > 3


@pytest.mark.parametrize("scene", FULL_SCALE, ids=[s.stem for s in FULL_SCALE])
def test_03b_every_full_scale_scene_renders_at_a_small_count(run_frameless, tmp_path, scene):
    """--sphere-count sets every generated sphere set's count: the crack's 35 million become 20,000,
    and its stress colours (one material a bin) still show."""
    out = tmp_path / "out.png"
    r = run_frameless("render", scene, "-o", out, "--width", 64, "--height", 64, "--sphere-count", 20000)
    assert r.returncode == 0, r.stderr
    image = np.asarray(Image.open(out)).astype(int)
    assert image.std() > 3
    if scene.stem == "crack":
        reddish = (image[..., 0] > image[..., 2] + 40).sum()
        assert reddish > 0, "no particle of the high-stress bins is seen"


def test_04_help_on_the_command_and_every_subcommand(run_frameless):
    top = run_frameless("--help")
    assert top.returncode == 0 and "render" in top.stdout
    sub = run_frameless("render", "--help")
    assert sub.returncode == 0
    for flag in ("--output", "--width", "--height", "--spp", "--threads"):
        assert flag in sub.stdout, flag


def test_05_threads_and_spp_flags(run_frameless, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run_frameless("render", "-o", a, "--width", 40, "--height", 30, "--threads", 1, "--spp", 4).returncode == 0
    assert run_frameless("render", "-o", b, "--width", 40, "--height", 30, "--threads", 2, "--spp", 4).returncode == 0
    assert np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b))), "threads change the picture"


def expect_user_error(r, *fragments):
    assert r.returncode == 2, f"exit {r.returncode}\nstdout: {r.stdout}\nstderr: {r.stderr}"
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected one line, got: {r.stderr!r}"
    for f in fragments:
        assert f in lines[0], f"{f!r} not in {lines[0]!r}"
    assert "Traceback" not in r.stderr and "terminate" not in r.stderr


def patched(**changes):
    scene = json.loads(json.dumps(MINIMAL))
    for pointer, value in changes.items():
        keys = pointer.split("__")
        node = scene
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        last = keys[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return scene


BAD_SCENES = {
    "radius_zero": (patched(objects__0__radius=0), "/objects/0/radius", "out of range"),
    "radius_negative": (patched(objects__0__radius=-2), "/objects/0/radius", "out of range"),
    "fov_zero": (patched(camera__fov=0), "/camera/fov", "out of range"),
    "fov_180": (patched(camera__fov=180), "/camera/fov", "out of range"),
    "ior_zero": (patched(materials__m={"type": "dielectric", "ior": 0}), "/materials/m/ior", "out of range"),
    "ior_negative": (patched(materials__m={"type": "dielectric", "ior": -1}), "/materials/m/ior", "out of range"),
    "up_zero": (patched(camera__up=[0, 0, 0]), "/camera/up", "zero vector"),
    "up_parallel": (patched(camera__up=[0, 0, 1]), "/camera/up", "parallel"),
    "unknown_key": (patched(objects__0__radiu=1), "/objects/0/radiu", "unknown key"),
    "unknown_top_key": (patched(camra={}), "/camra", "did you mean \"camera\""),
    "unknown_object_type": (patched(objects__0__type="torus"), "/objects/0/type", "unknown value"),
    "unknown_material_type": (patched(materials__m={"type": "glass"}), "/materials/m/type", "unknown value"),
    "unknown_material": (patched(objects__0__material="gold"), "/objects/0/material", "unknown material"),
    "wrong_type": (patched(objects__0__radius="big"), "/objects/0/radius", "expected a number"),
    "wrong_vector": (patched(camera__eye=[0, 0]), "/camera/eye", "3 numbers"),
    "empty_scene": (patched(objects=[]), "/objects", "no objects"),
    "mesh_missing": (patched(objects__0={"type": "mesh", "file": "nothere.obj", "material": "m"}),
                     "/objects/0/file", "does not exist"),
}


@pytest.mark.parametrize("case", BAD_SCENES, ids=list(BAD_SCENES))
def test_06_bad_scenes_exit_2_naming_file_path_and_problem(run_frameless, tmp_path, case):
    scene, pointer, problem = BAD_SCENES[case]
    path = write_scene(tmp_path, scene)
    r = run_frameless("render", path, "-o", tmp_path / "out.png")
    expect_user_error(r, str(path), pointer, problem)
    assert not (tmp_path / "out.png").exists(), "no image for a bad scene"


@pytest.mark.parametrize("literal,pointer", [("NaN", "/objects/0/radius"), ("Infinity", "/objects/0/radius"),
                                             ("1e999", "/objects/0/radius"), ("-1e999", "/objects/0/radius")])
def test_07_nan_and_infinite_numbers(run_frameless, tmp_path, literal, pointer):
    text = json.dumps(MINIMAL).replace('"radius": 1', f'"radius": {literal}')
    r = run_frameless("render", write_scene(tmp_path, text), "-o", tmp_path / "out.png")
    expect_user_error(r, "scene.json", pointer)


def test_08_invalid_json_names_line_and_column(run_frameless, tmp_path):
    path = write_scene(tmp_path, '{\n  "camera": {"eye": [0, 0, 5],,}\n}')
    r = run_frameless("render", path, "-o", tmp_path / "out.png")
    expect_user_error(r, f"{path}:2:", "/camera", "invalid JSON")


def test_09_missing_scene_file(run_frameless, tmp_path):
    r = run_frameless("render", tmp_path / "nope.json", "-o", tmp_path / "out.png")
    expect_user_error(r, "nope.json", "does not exist")


def test_10_mesh_that_fails_to_load(run_frameless, tmp_path):
    (tmp_path / "broken.obj").write_text("v 0 0 0\nv 1 0\nf 1 2 9\n")
    (tmp_path / "empty.ply").write_text("ply\nformat ascii 1.0\nend_header\n")
    for name in ("broken.obj", "empty.ply"):
        scene = patched(objects__0={"type": "mesh", "file": name, "material": "m"})
        r = run_frameless("render", write_scene(tmp_path, scene), "-o", tmp_path / "out.png")
        expect_user_error(r, "scene.json", "/objects/0/file", name)


@pytest.mark.parametrize("output,problem", [("/nonexistent-dir/out.png", "does not exist"),
                                            ("out.unknownformat", "cannot write images of type"),
                                            (".", "directory")])
def test_11_unwritable_output(run_frameless, tmp_path, output, problem):
    out = output if output.startswith("/") or output == "." else str(tmp_path / output)
    r = run_frameless("render", "-o", out)
    expect_user_error(r, problem)


def test_12_unwritable_output_file_permissions(run_frameless, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    out = locked / "out.png"
    out.write_text("")
    out.chmod(0o444)
    locked.chmod(0o555)
    try:
        r = run_frameless("render", "-o", out, "--width", 8, "--height", 8)
        if os.geteuid() == 0 and r.returncode == 0:
            pytest.skip("root writes through read-only permissions")
        expect_user_error(r, str(out), "cannot write")
    finally:
        locked.chmod(0o755)


def test_13_bad_flags_exit_2(run_frameless, tmp_path):
    assert run_frameless("render", "-o", tmp_path / "o.png", "--width", 0).returncode == 2
    assert run_frameless("render", "-o", tmp_path / "o.png", "--bogus").returncode == 2
    assert run_frameless("render").returncode == 2, "-o is required"
    assert run_frameless("explode").returncode == 2


def test_14_stanford_bunny_through_assimp(run_frameless, tmp_path, shared_data):
    bunny = shared_data / "stanford_bunny" / "stanford-bunny.obj"
    if not bunny.exists():
        pytest.skip(f"{bunny} not present")
    scene = {
        "camera": {"eye": [0, 0.1, 0.35], "look_at": [-0.02, 0.1, 0], "fov": 40},
        "materials": {"clay": {"type": "diffuse", "color": [0.8, 0.7, 0.6]}},
        "lights": [{"type": "point", "position": [1, 2, 2]}],
        "objects": [{"type": "mesh", "file": str(bunny), "material": "clay"}],
    }
    out = tmp_path / "bunny.png"
    r = run_frameless("render", write_scene(tmp_path, scene), "-o", out, "--width", 64, "--height", 64)
    assert r.returncode == 0, r.stderr
    image = np.asarray(Image.open(out)).astype(float)
    covered = (image.sum(axis=2) > 0).mean()
    assert 0.1 < covered < 0.9, f"the bunny covers {covered:.0%} of the image"


def render_array(run_frameless, tmp_path, *args, name="out.png"):
    out = tmp_path / name
    r = run_frameless("render", *args, "-o", out, "--width", 96, "--height", 72)
    assert r.returncode == 0, r.stderr
    return np.asarray(Image.open(out)).astype(float)


def test_15_shadow_methods_from_the_command_line(run_frameless, tmp_path):
    # The default scene's light is a sphere: every soft method changes the shadows' edges only.
    hard = render_array(run_frameless, tmp_path, "--shadows", "hard", name="hard.png")
    for method, extra in [("beam", ["--shadow-rays", "32"]), ("approximate", []), ("stochastic", ["--spp", "16"])]:
        soft = render_array(run_frameless, tmp_path, "--shadows", method, *extra, name=f"{method}.png")
        changed = (np.abs(soft - hard).max(axis=2) > 8).mean()
        assert 0.001 < changed < 0.2, f"{method}: {changed:.2%} of pixels differ from hard shadows"
    r = run_frameless("render", "-o", tmp_path / "x.png", "--shadows", "fuzzy")
    assert r.returncode == 2 and "fuzzy" in r.stderr
    # A ray count on a method without rays is the scene's error, located at /shadows/rays.
    r = run_frameless("render", "-o", tmp_path / "x.png", "--shadows", "hard", "--shadow-rays", "8")
    assert r.returncode == 2 and "/shadows/rays" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_16_moving_objects_follow_the_time_flag(run_frameless, tmp_path):
    scene = ROOT / "scenes" / "bouncing.json"
    a = render_array(run_frameless, tmp_path, scene, "--time", "0", name="t0.png")
    b = render_array(run_frameless, tmp_path, scene, "--time", "0.3", name="t1.png")
    again = render_array(run_frameless, tmp_path, scene, "--time", "0", name="t0b.png")
    assert np.array_equal(a, again), "the same time gives the same picture"
    moved = (np.abs(a - b).max(axis=2) > 8).mean()
    assert moved > 0.02, f"only {moved:.2%} of pixels changed between t = 0 and t = 0.3"


def test_17_nurbs_impeller_from_a_surfaces_file(run_frameless, tmp_path, shared_data):
    surfaces = shared_data / "nurbs_impeller" / "impeller_nurbs128.json"
    if not surfaces.exists():
        pytest.skip(f"{surfaces} not present")
    scene = {
        "camera": {"eye": [0, -160, 120], "look_at": [0, 0, -20], "up": [0, 0, 1], "fov": 45},
        "lights": [{"type": "point", "position": [100, -200, 300]}],
        "ambient": {"type": "constant", "color": [0.2, 0.2, 0.22]},
        "materials": {"steel": {"type": "diffuse", "color": [0.7, 0.72, 0.75]}},
        "objects": [{"type": "nurbs_set", "file": str(surfaces), "material": "steel"}],
    }
    image = render_array(run_frameless, tmp_path, write_scene(tmp_path, scene))
    covered = (image.sum(axis=2) > 0).mean()
    # 247 trimmed surfaces drawn untrimmed (the file holds no trimming curves).
    assert 0.1 < covered < 0.7, f"the impeller covers {covered:.0%} of the image"
    # A broken surface in such a file is located inside that file.
    data = json.loads(surfaces.read_text())
    data["surfaces"][5]["weights"][0] = -1
    bad = tmp_path / "bad_surfaces.json"
    bad.write_text(json.dumps(data))
    scene["objects"][0]["file"] = str(bad)
    r = run_frameless("render", write_scene(tmp_path, scene, "bad.json"), "-o", tmp_path / "b.png")
    assert r.returncode == 2 and f"{bad}: /surfaces/5/weights/0" in r.stderr, r.stderr


def test_20_help_shows_the_defaults(run_frameless):
    serve = run_frameless("serve", "--help").stdout
    assert "=8080" in serve and "=127.0.0.1" in serve and "=frameless" in serve, serve
    assert "the scene's render width" in serve
    assert "=5" in run_frameless("bench", "--help").stdout, "bench --seconds shows its default"


@pytest.mark.parametrize("args,says", [
    (["rendr"], "frameless: no command 'rendr' (did you mean render?); the commands are render, bench, serve"),
    (["render", "--widht", "100", "-o", "x.png"], "frameless: unknown option --widht (did you mean --width?)"),
    (["serve", "--prot", "1"], "frameless: unknown option --prot (did you mean --port?)"),
    (["bench", "--zzzzzz"], "frameless: unknown option --zzzzzz"),
])
def test_21_cli_mistakes_are_one_line_with_a_suggestion(run_frameless, args, says):
    r = run_frameless(*args)
    assert r.returncode == 2
    first = r.stderr.splitlines()[0]
    assert first == says, r.stderr


def test_22_serve_renders_at_the_scenes_size_unless_told(frameless_bin):
    import re
    import subprocess
    for extra, size in (([], "600x400"), (["--width", "320", "--height", "200"], "320x200")):
        p = subprocess.Popen([str(frameless_bin), "serve", str(ROOT / "scenes" / "bouncing.json"), "--port", "0",
                              *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = p.stdout.readline()
        finally:
            p.terminate()
            p.wait(timeout=15)
        assert re.search(rf"\b{size}\b", line), line


def test_23_a_view_is_reproduced_by_its_camera_json_or_flags(run_frameless, tmp_path):
    """The page's 'copy camera' JSON (the protocol's camera members) and --eye/--look-at/--up/--fov
    render the same image as the camera they describe; mistakes are one line naming the place."""
    from PIL import Image
    camera = {"eye": [1.5, 1.2, 5.0], "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 35}
    file = tmp_path / "camera.json"
    file.write_text(json.dumps(camera))
    shots = {}
    for name, args in {"text": ["--camera", json.dumps(camera)], "file": ["--camera", file],
                       "flags": ["--eye", 1.5, 1.2, 5.0, "--look-at", 0, 0.8, 0, "--up", 0, 1, 0, "--fov", 35],
                       "scene": []}.items():
        out = tmp_path / f"{name}.png"
        r = run_frameless("render", "-o", out, "--width", 48, "--height", 36, *args)
        assert r.returncode == 0, r.stderr
        shots[name] = np.asarray(Image.open(out)).astype(int)
    assert np.array_equal(shots["text"], shots["file"]) and np.array_equal(shots["text"], shots["flags"])
    assert not np.array_equal(shots["text"], shots["scene"]), "it is not the scene's camera"
    for args, says in ((["--camera", '{"eye": [0, 1], "look_at": [0, 0, 0], "fov": 40}'], "--camera: /eye:"),
                       (["--eye", 0, 0.8, 0, "--look-at", 0, 0.8, 0], "--look-at must differ from eye"),
                       (["--camera", tmp_path / "missing.json"], "missing.json: does not exist")):
        r = run_frameless("render", "-o", tmp_path / "x.png", *args)
        assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_24_long_work_shows_its_progress_on_a_terminal_and_in_log_lines_otherwise(frameless_bin, tmp_path):
    """A render of a few seconds: on a terminal a bar redrawn in place (percentage, rate, time
    left) ended by "done in"; with stderr a pipe, log lines instead; a quick render shows none.
    The rate is scaled to its size ("M rays/s", never "0.00 Mrays/s")."""
    import pty
    import re
    import subprocess
    args = [str(frameless_bin), "render", "-o", str(tmp_path / "big.png"), "--width", "1024", "--height", "1024",
            "--spp", "4", "--threads", "1"]
    primary, secondary = pty.openpty()
    try:
        r = subprocess.run(args, stdout=subprocess.PIPE, stderr=secondary, timeout=300, text=True)
        os.close(secondary)
        secondary = None
        terminal = b""
        while True:
            try:
                chunk = os.read(primary, 65536)
            except OSError:  # the pty is drained once its other end closed
                break
            if not chunk:
                break
            terminal += chunk
    finally:
        if secondary is not None:
            os.close(secondary)
        os.close(primary)
    assert r.returncode == 0
    text = terminal.decode()
    frames = [f for f in text.split("\r") if f.strip()]
    assert len(frames) >= 2 and all("rendering [" in f for f in frames), text
    assert "%" in frames[0] and "rows/s" in frames[0] and "left" in frames[0], frames[0]
    assert "100%" in frames[-1] and "done in" in frames[-1] and text.endswith("\n"), frames[-1]
    assert re.search(r"\(\d+\.\d\d M rays/s\)", r.stdout), r.stdout

    piped = subprocess.run(args, capture_output=True, text=True, timeout=300)
    lines = piped.stderr.splitlines()
    assert lines and lines[0].startswith("frameless info: rendering ") and "%" in lines[0], piped.stderr
    assert lines[-1].startswith("frameless info: rendering: done in"), piped.stderr
    assert "\r" not in piped.stderr and "\033" not in piped.stderr

    quick = subprocess.run([str(frameless_bin), "render", "-o", str(tmp_path / "small.png"), "--width", "32",
                            "--height", "32"], capture_output=True, text=True, timeout=60)
    assert quick.returncode == 0 and quick.stderr == "", quick.stderr


def test_25_serve_takes_a_folder_default_first_leaving_out_what_does_not_load(frameless_bin, tmp_path):
    """A folder's scenes are served in name order with default.json first; one that does not
    load is one warning line and left out; a folder where none loads is one error line, exit 2."""
    import shutil
    import subprocess
    folder = tmp_path / "scenes"
    folder.mkdir()
    for name in ("default", "a", "b"):
        shutil.copy(ROOT / "scenes" / "default.json", folder / f"{name}.json")
    (folder / "broken.json").write_text('{"objects": [{"type": "sphere", "radius": 0}]}')
    (folder / "notes.txt").write_text("not a scene")
    p = subprocess.Popen([str(frameless_bin), "serve", str(folder), "--port", "0"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
    finally:
        p.terminate()
        p.wait(timeout=15)
    stderr = p.stderr.read()
    assert 'serving "default" and 2 more scenes' in line, (line, stderr)
    warnings = [l for l in stderr.splitlines() if "not serving" in l]
    assert len(warnings) == 1 and "broken.json: /camera: missing required key" in warnings[0], stderr
    (folder / "a.json").unlink(), (folder / "b.json").unlink(), (folder / "default.json").unlink()
    r = subprocess.run([str(frameless_bin), "serve", str(folder), "--port", "0"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith(f"frameless: {folder}: none of the folder's scenes loads"), r.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    r = subprocess.run([str(frameless_bin), "serve", str(empty), "--port", "0"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "no scene files" in r.stderr, r.stderr


def test_26_aovs_go_to_exr_only_and_are_named(run_frameless, tmp_path):
    """--aov picks an EXR's channels; elsewhere, or a name that is none, is one line, exit 2.
    (The values an EXR holds are checked in image_test.cpp, read back through OpenImageIO.)"""
    ok = run_frameless("render", "-o", str(tmp_path / "a.exr"), "--width", "32", "--height", "24", "--aov", "depth")
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "a.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01"
    for args, says in ((["-o", str(tmp_path / "a.png"), "--aov", "depth"], "only EXR files hold AOVs, not .png"),
                       (["-o", str(tmp_path / "b.exr"), "--aov", "albedo"], '"albedo" is not a channel')):
        r = run_frameless("render", *args, "--width", "32", "--height", "24")
        assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_27_image_files_go_through_a_module_opened_on_first_use(frameless_bin, tmp_path):
    """OpenImageIO (260 shared libraries) is not linked into the binary, so a command that writes
    no image never loads it; without its codec module the binary still renders raw frames, and an
    image it cannot write is one line, exit 2, naming the module and where it looked."""
    needed = subprocess.run(["ldd", str(frameless_bin)], capture_output=True, text=True, check=True).stdout
    assert "libOpenImageIO" not in needed, needed
    alone = tmp_path / "bin" / "frameless"
    alone.parent.mkdir()
    shutil.copy(frameless_bin, alone)
    r = subprocess.run([str(alone), "render", "-o", str(tmp_path / "a.png"), "--width", "8", "--height", "8"],
                       capture_output=True, text=True, timeout=120)
    expect_user_error(r, "images cannot be read or written", "libframeless_image_codec.so is not installed",
                      str(alone.parent))
    raw = tmp_path / "frames.rgb"
    path = tmp_path / "path.json"
    path.write_text(json.dumps({"cameras": [{"eye": [0, 1, 5], "look_at": [0, 0, 0], "fov": 40}]}))
    r = subprocess.run([str(alone), "render", "--camera-path", str(path), "-o", str(raw), "--width", "8", "--height", "8"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert raw.stat().st_size == 8 * 8 * 3
    # A server without it stops before serving (it could not send stills), the same line last.
    r = subprocess.run([str(alone), "serve", "--port", "0"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "serving" not in r.stdout, r.stdout + r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("frameless: images cannot be read or written"), r.stderr
    assert "terminate" not in r.stderr
    shutil.copy(frameless_bin.parent / "libframeless_image_codec.so", alone.parent)
    r = subprocess.run([str(alone), "render", "-o", str(tmp_path / "a.png"), "--width", "8", "--height", "8"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert np.asarray(Image.open(tmp_path / "a.png")).shape == (8, 8, 3)


def test_28_the_server_takes_no_transparent_huge_pages(frameless_bin):
    """Embree asks for huge pages on every block it allocates; on a virtual machine a fresh one
    costs milliseconds, which made a 35-million-sphere build 5x slower, so the process turns them
    off for itself (the kernel shows it as THP_enabled 0), whatever the system's setting."""
    p = subprocess.Popen([str(frameless_bin), "serve", str(ROOT / "scenes" / "bouncing.json"), "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        status = pathlib.Path(f"/proc/{p.pid}/status").read_text()
    finally:
        p.terminate()
        p.wait(timeout=15)
    assert "serving" in line, line + p.stderr.read()
    flags = dict(l.split(":", 1) for l in status.splitlines() if ":" in l)
    if "THP_enabled" not in flags:
        pytest.skip("this kernel's /proc/PID/status has no THP_enabled line (before Linux 5.0)")
    assert flags["THP_enabled"].strip() == "0", status
