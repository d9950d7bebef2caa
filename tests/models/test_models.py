"""A user's own model as authored (issue 36): `frameless render` of the Cornell boxes of
../shared/data with their own materials and light, the OBJ and a GLB made from it alike, a
textured glTF made here with trimesh showing each texel where its UVs put it, and bad files
as one line with exit code 2."""
import json
import math
import shutil
import struct

import numpy as np
import pytest
from PIL import Image

W, H = 160, 160


def render(run_frameless, scene, out, *args, width=W, height=H):
    r = run_frameless("render", scene, "-o", out, "--width", width, "--height", height, *args, timeout=180)
    return r, (np.asarray(Image.open(out).convert("RGB")).astype(float) if r.returncode == 0 else None)


def region(image, x0, x1, y0, y1):
    """The mean colour of a box given in fractions of the image."""
    h, w = image.shape[:2]
    return image[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)].reshape(-1, 3).mean(axis=0)


def test_01_the_cornell_box_has_its_own_walls_and_its_ceiling_lights_it(run_frameless, shared_data, tmp_path):
    obj = shared_data / "cornell_box" / "CornellBox-Original.obj"
    r, image = render(run_frameless, obj, tmp_path / "box.png")
    assert r.returncode == 0, r.stderr
    assert "default" not in r.stderr, f"the box has its own light: {r.stderr}"
    # The framing camera looks into the open front: left wall red, right wall green.
    left, right = region(image, 0.17, 0.25, 0.4, 0.6), region(image, 0.75, 0.83, 0.4, 0.6)
    assert left[0] > 3 * left[1] and left[0] > 60, f"left wall {left}"
    assert right[1] > 2 * right[0] and right[1] > 40, f"right wall {right}"
    # The ceiling light lights the floor (far above the ambient's 0.15 of its white) and the
    # light itself is seen white.
    floor = region(image, 0.3, 0.45, 0.78, 0.82)
    assert floor.max() > 0.3 * 255, f"floor {floor}"
    assert image[int(0.2 * H):int(0.3 * H), int(0.4 * W):int(0.6 * W)].max() >= 250, "the light is seen"
    # Soft shadows: the beam method's penumbrae give the floor more than two levels of light.
    floor_row = image[int(0.81 * H), int(0.2 * W):int(0.8 * W), 0]
    assert len(np.unique(np.round(floor_row / 8))) >= 4, f"hard-edged floor: {np.unique(floor_row)}"


def test_02_the_sphere_box_has_its_mirror_and_its_glass(run_frameless, shared_data, tmp_path):
    obj = shared_data / "cornell_box" / "CornellBox-Sphere.obj"
    r, image = render(run_frameless, obj, tmp_path / "spheres.png")
    assert r.returncode == 0, r.stderr
    # The same box with every material diffuse white (a scene file overriding them by name).
    names = [l.split()[1] for l in obj.with_suffix(".mtl").read_text().splitlines() if l.startswith("newmtl")]
    doc = {"materials": {"white": {"type": "diffuse", "color": [0.7, 0.7, 0.7]}},
           "shadows": {"method": "beam"},
           "objects": [{"type": "model", "file": str(obj), "materials": {n: "white" for n in names}}]}
    (tmp_path / "plain.json").write_text(json.dumps(doc))
    r, plain = render(run_frameless, tmp_path / "plain.json", tmp_path / "plain.png")
    assert r.returncode == 0, r.stderr
    # Where the spheres are, the mirror and the glass show the room (its red and blue walls),
    # which white diffuse spheres do not.
    spheres = image[int(0.55 * H):int(0.75 * H), int(0.25 * W):int(0.75 * W)].reshape(-1, 3)
    white = plain[int(0.55 * H):int(0.75 * H), int(0.25 * W):int(0.75 * W)].reshape(-1, 3)
    saturation = lambda px: (px.max(axis=1) - px.min(axis=1)).mean()
    assert saturation(spheres) > 2 * saturation(white) + 5, (saturation(spheres), saturation(white))


def glb_of_obj(obj, out):
    """The OBJ as a GLB written by trimesh: its faces by material (read here: trimesh 4.5's OBJ
    reader gets this file's relative indices wrong), each material as glTF says it: the MTL's
    name, Kd as baseColorFactor, metallicFactor 0, Ke as emissiveFactor times
    KHR_materials_emissive_strength (which trimesh does not write: added to its JSON)."""
    trimesh = pytest.importorskip("trimesh")
    vertices, faces, kd, ke, current = [], {}, {}, {}, None
    for line in obj.read_text().splitlines():
        parts = line.split("#")[0].split()
        if parts[:1] == ["v"]:
            vertices.append([float(v) for v in parts[1:4]])
        elif parts[:1] == ["usemtl"]:
            current = parts[1]
        elif parts[:1] == ["f"]:
            corner = [int(c.split("/")[0]) for c in parts[1:]]
            corner = [c - 1 if c > 0 else len(vertices) + c for c in corner]
            faces.setdefault(current, []).extend([corner[0], corner[k], corner[k + 1]] for k in range(1, len(corner) - 1))
    for line in obj.with_suffix(".mtl").read_text().splitlines():
        parts = line.split("#")[0].split()
        if parts[:1] == ["newmtl"]:
            current = parts[1]
        elif parts[:1] in (["Kd"], ["Ke"]):
            (kd if parts[0] == "Kd" else ke)[current] = [float(v) for v in parts[1:4]]
    scene = trimesh.Scene()
    for name, fs in faces.items():
        e = ke.get(name, [0, 0, 0])
        material = trimesh.visual.material.PBRMaterial(
            name=name, baseColorFactor=kd[name] + [1.0], metallicFactor=0.0, roughnessFactor=0.8,
            emissiveFactor=[v / max(e) for v in e] if max(e) > 0 else None)
        mesh = trimesh.Trimesh(vertices=vertices, faces=fs, process=False,
                               visual=trimesh.visual.TextureVisuals(material=material))
        scene.add_geometry(mesh, geom_name=name)
    glb = scene.export(file_type="glb")
    length, kind = struct.unpack_from("<II", glb, 12)
    doc = json.loads(glb[20:20 + length])
    for m in doc["materials"]:
        e = ke.get(m.get("name"), [0, 0, 0])
        if max(e) > 1:
            m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": max(e)}}
            doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), kind) + text + glb[20 + length:]
    out.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def test_03_the_obj_and_a_glb_made_from_it_give_the_same_picture(run_frameless, shared_data, tmp_path):
    obj = shared_data / "cornell_box" / "CornellBox-Original.obj"
    glb = tmp_path / "box.glb"
    glb_of_obj(obj, glb)
    r, from_obj = render(run_frameless, obj, tmp_path / "obj.png")
    assert r.returncode == 0, r.stderr
    r, from_glb = render(run_frameless, glb, tmp_path / "glb.png")
    assert r.returncode == 0, r.stderr
    assert "default" not in r.stderr, f"the GLB's emitter is its light: {r.stderr}"
    difference = np.abs(from_obj - from_glb)
    # Within noise: the same camera, materials and light; triangles split or joined differently
    # move a few edge pixels.
    assert difference.mean() < 1.0 and (difference.max(axis=2) > 16).mean() < 0.01, \
        f"mean {difference.mean():.2f}, {(difference.max(axis=2) > 16).mean():.1%} of pixels off by more than 16"


def test_04_a_textured_gltf_shows_each_texel_where_its_uvs_put_it(run_frameless, tmp_path):
    trimesh = pytest.importorskip("trimesh")
    # A 4x4 texture of distinct colours (all below 0.8, so lit by 1 + the ambient they stay
    # under white), on a unit quad facing +z with UVs (0,0) at its bottom-left corner.
    rng = np.random.default_rng(7)
    texels = rng.integers(20, 200, size=(4, 4, 3), dtype=np.uint8)
    texture = Image.fromarray(texels, "RGB")
    quad = trimesh.Trimesh(vertices=[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]],
                           process=False)
    # Matte (roughness 1, not metallic): the table's diffuse, whose colour is the texel's.
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=texture, metallicFactor=0.0, roughnessFactor=1.0)
    quad.visual = trimesh.visual.TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]], material=material)
    scene = trimesh.Scene(quad)
    (tmp_path / "quad.glb").write_bytes(scene.export(file_type="glb"))
    # Seen straight on by a camera that the quad fills exactly, lit by one far light from the
    # camera's side (so n.l is 1 within 1e-4 across it): the scene file places the model.
    half = math.radians(30) / 2
    doc = {"camera": {"eye": [0, 0, 1 / math.tan(half)], "look_at": [0, 0, 0], "fov": 30},
           "ambient": {"type": "constant", "color": [0, 0, 0]},
           "lights": [{"type": "point", "position": [0, 0, 1e4], "color": [1, 1, 1]}],
           "materials": {"flat": {"type": "diffuse"}},
           "objects": [{"type": "model", "file": "quad.glb"}]}
    (tmp_path / "quad.json").write_text(json.dumps(doc))
    r, image = render(run_frameless, tmp_path / "quad.json", tmp_path / "quad.png", width=256, height=256)
    assert r.returncode == 0, r.stderr
    # Texel (i, j) of the image's row j from the top: its centre is at pixel 64 i + 32, 64 j + 32
    # (the image's top row is at the quad's top, v = 1).
    for j in range(4):
        for i in range(4):
            got = image[64 * j + 32, 64 * i + 32]
            want = texels[j, i].astype(float)
            assert np.abs(got - want).max() <= 2, f"texel ({i}, {j}): rendered {got}, texture {want}"


def test_05_bad_model_files_are_one_line_naming_the_file_with_exit_2(run_frameless, tmp_path):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box()
    good = box.export(file_type="glb")
    cut = tmp_path / "cut.glb"
    cut.write_bytes(good[:len(good) // 2])
    empty = tmp_path / "empty.gltf"
    empty.write_text(json.dumps({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
                                 "nodes": [{"name": "nothing"}]}))
    for path, problem in ((cut, "cannot load model"), (empty, "holds no triangles"),
                          (tmp_path / "absent.obj", "absent.obj")):
        r = run_frameless("render", path, "-o", tmp_path / "x.png", "--width", 16, "--height", 16)
        lines = [l for l in r.stderr.splitlines() if l.strip()]
        assert r.returncode == 2, (path, r.returncode, r.stderr)
        assert len(lines) == 1 and str(path.name) in lines[0] and problem in lines[0], r.stderr


def test_06_a_missing_texture_is_a_warning_and_the_flat_colour(run_frameless, tmp_path):
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                    "usemtl painted\nf 1/1 2/2 3/3\n")
    (tmp_path / "m.mtl").write_text("newmtl painted\nKd 0.2 0.6 0.9\nmap_Kd gone.png\n")
    r, image = render(run_frameless, tmp_path / "m.obj", tmp_path / "m.png")
    assert r.returncode == 0, r.stderr
    assert "gone.png" in r.stderr and "flat colour" in r.stderr, r.stderr
    # Its flat colour, Kd, lit: blue over green over red.
    centre = image[H // 2, W // 2]
    assert centre[2] > centre[1] > centre[0], centre


def test_07_serve_lists_a_folder_of_models_with_its_scenes(tmp_path, shared_data):
    from service_fixtures import LiveServer
    import asyncio
    import websockets
    folder = tmp_path / "models"
    folder.mkdir()
    for f in ("CornellBox-Original.obj", "CornellBox-Original.mtl"):
        shutil.copy(shared_data / "cornell_box" / f, folder / f)
    (folder / "sphere.json").write_text(json.dumps({
        "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]}, "materials": {"m": {"type": "diffuse"}},
        "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]}))
    s = LiveServer(folder)
    try:
        async def hello():
            async with websockets.connect(s.ws) as ws:
                await ws.send(json.dumps({"type": "hello", "version": 3}))
                while True:
                    m = await asyncio.wait_for(ws.recv(), 30)
                    if isinstance(m, str) and json.loads(m)["type"] == "hello":
                        return json.loads(m)
        h = asyncio.run(hello())
    finally:
        s.stop()
    names = [x["name"] if isinstance(x, dict) else x for x in h["scenes"]]
    assert "CornellBox-Original" in names and "sphere" in names, h["scenes"]
