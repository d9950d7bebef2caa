"""Files that once crashed, hung or over-allocated the loaders: every one is now exit code 2 and
one line naming the file and JSON path, well within a time-out, whatever it is (malformed meshes,
absurd sphere sets, image headers, FIFOs, /dev/zero, directories, tessellations past the scene
budget)."""
import json
import os

import pytest

from hostile_inputs import IMAGE_FILES, MESH_FILES, SPHERE_SET_FILES

MATERIALS = {"m": {"type": "diffuse"}}
CAMERA = {"eye": [0, 0, 5], "look_at": [0, 0, 0]}
LIGHTS = [{"type": "point", "position": [2, 3, 4]}]


def scene_with(tmp_path, obj, textures=None, name="scene.json"):
    doc = {"camera": CAMERA, "materials": MATERIALS, "lights": LIGHTS, "objects": [obj]}
    if textures:
        doc["textures"] = textures
        doc["materials"] = {"m": {"type": "diffuse", "texture": "t"}}
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def expect_user_error(run_frameless, tmp_path, scene, *needles):
    r = run_frameless("render", scene, "-o", tmp_path / "out.png", "--width", 16, "--height", 16, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, f"exit {r.returncode}: {r.stderr[-600:]}"
    assert len(lines) == 1, r.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("kind", sorted(MESH_FILES))
def test_01_malformed_meshes(run_frameless, tmp_path, kind):
    name, data = MESH_FILES[kind]
    (tmp_path / name).write_bytes(data)
    scene = scene_with(tmp_path, {"type": "mesh", "file": name, "material": "m"})
    expect_user_error(run_frameless, tmp_path, scene, "scene.json: /objects/0/file")


@pytest.mark.parametrize("kind", sorted(SPHERE_SET_FILES))
def test_02_absurd_sphere_sets(run_frameless, tmp_path, kind):
    (tmp_path / "s.bin").write_bytes(SPHERE_SET_FILES[kind])
    scene = scene_with(tmp_path, {"type": "sphere_set", "file": "s.bin", "material": "m"})
    expect_user_error(run_frameless, tmp_path, scene, "/objects/0/file")


@pytest.mark.parametrize("kind", sorted(IMAGE_FILES))
def test_03_image_headers_are_checked_before_decoding(run_frameless, tmp_path, kind):
    (tmp_path / "t.png").write_bytes(IMAGE_FILES[kind])
    scene = scene_with(tmp_path, {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                       textures={"t": {"type": "image", "file": "t.png"}})
    expect_user_error(run_frameless, tmp_path, scene, "/textures/t/file")


SPECIAL_USES = {
    "mesh": lambda f: ({"type": "mesh", "file": f, "material": "m"}, None, "/objects/0/file"),
    "sphere_set": lambda f: ({"type": "sphere_set", "file": f, "material": "m"}, None, "/objects/0/file"),
    "bezier_patches": lambda f: ({"type": "bezier_patches", "file": f, "material": "m"}, None, "/objects/0/file"),
    "nurbs_set": lambda f: ({"type": "nurbs_set", "file": f, "material": "m"}, None, ""),
    "image": lambda f: ({"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                        {"t": {"type": "image", "file": f}}, "/textures/t/file"),
}


@pytest.mark.parametrize("special", ["fifo", "dev_zero", "directory"])
@pytest.mark.parametrize("use", sorted(SPECIAL_USES))
def test_04_fifos_devices_and_folders_are_refused_without_blocking(run_frameless, tmp_path, use, special):
    if special == "fifo":
        os.mkfifo(tmp_path / "special")
        target = "special"
    elif special == "dev_zero":
        target = "/dev/zero"
    else:
        (tmp_path / "folder").mkdir()
        target = "folder"
    obj, textures, where = SPECIAL_USES[use](target)
    scene = scene_with(tmp_path, obj, textures)
    line = expect_user_error(run_frameless, tmp_path, scene, where)
    assert "regular file" in line or "does not exist" in line, line


@pytest.mark.parametrize("special", ["fifo", "dev_zero", "directory"])
def test_05_the_scene_itself_must_be_a_regular_file(run_frameless, tmp_path, special):
    if special == "fifo":
        os.mkfifo(tmp_path / "scene.json")
        scene = tmp_path / "scene.json"
    elif special == "dev_zero":
        scene = "/dev/zero"
    else:
        scene = tmp_path
    line = expect_user_error(run_frameless, tmp_path, scene)
    assert "not a regular file" in line, line


def test_06_tessellation_and_generators_are_held_to_the_scene_budget(run_frameless, tmp_path):
    patch = "1\n3 3\n" + "".join(f"{i % 4} {i // 4} 0\n" for i in range(16))
    (tmp_path / "p.bpt").write_text(patch * 1)
    big = {"type": "bezier_patches", "file": "p.bpt", "tessellate": 1024, "material": "m"}
    # One patch at 1024 x 1024 fits; the same scene with 32 patches (the teapot) does not.
    (tmp_path / "many.bpt").write_text("32\n" + ("3 3\n" + "".join(f"{i % 4} {i // 4} 0\n" for i in range(16))) * 32)
    big["file"] = "many.bpt"
    line = expect_user_error(run_frameless, tmp_path, scene_with(tmp_path, big), "/objects/0/tessellate",
                             "scene budget")
    knot = {"type": "mesh", "generate": {"shape": "torus_knot", "segments": 100000, "sides": 500}, "material": "m"}
    expect_user_error(run_frameless, tmp_path, scene_with(tmp_path, knot), "/objects/0/generate", "scene budget")
    assert "MiB" in line


def test_07_running_out_of_memory_is_one_line_not_a_crash(frameless_bin, tmp_path):
    # Embree's NULL buffers and failed builds, and any allocation past what the budget foresaw,
    # under an address-space limit far below what the scene needs.
    import resource
    import subprocess
    scene = scene_with(tmp_path, {"type": "sphere_set", "generate": {"count": 20_000_000, "min": [-1, -1, -1],
                                  "max": [1, 1, 1], "radius": [0.001, 0.002]}, "material": "m"})
    for limit_mib in (700, 1000, 1400):
        def limit():
            resource.setrlimit(resource.RLIMIT_AS, (limit_mib << 20, limit_mib << 20))
        r = subprocess.run([str(frameless_bin), "render", str(scene), "-o", str(tmp_path / "o.png"), "--width", "8",
                            "--height", "8", "--threads", "1"], capture_output=True, text=True, timeout=300,
                           preexec_fn=limit)
        # Progress lines ("frameless info: ...") come when a phase takes over a second, as on a
        # loaded machine; the error itself is one line.
        lines = [l for l in r.stderr.strip().splitlines() if not l.startswith("frameless info:")]
        assert r.returncode in (1, 2) and len(lines) == 1 and "out of memory" in lines[0], (limit_mib, r)
