#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (tests/fuzz/corpus/TARGET/): the protocol vectors, the
shipped scenes, every hostile input the tests know (tests/hostile_inputs.py) and the bad client
messages the service tests send. Deterministic; run it again after adding a reproducer and
commit what changes:  .venv/bin/python tests/fuzz/make_corpus.py"""
import base64
import json
import pathlib
import shutil
import struct
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from hostile_inputs import IMAGE_FILES, MESH_FILES, SPHERE_SET_FILES  # noqa: E402

CORPUS = ROOT / "tests" / "fuzz" / "corpus"
# The first byte of a scene-target input picks the kind (server/fuzz/fuzz_scene.cpp).
SCENE, PLY, OBJ, SPHERES, BPT, NURBS, PNG, CAMERA_PATH, NRRD, RAW_VOLUME, GLTF, GLB, MTL = range(13)


def client_message_seeds():
    vectors = ROOT / "proto" / "vectors"
    seeds = {f.stem: f.read_bytes() for f in sorted(vectors.glob("client_*.json"))}
    # The first messages a server refuses (the handshake vectors; the binary ones are frames).
    seeds.update({f.stem: f.read_bytes() for f in sorted(vectors.glob("handshake_*.json"))
                  if f.stem != "handshake_oversized"})  # the size limit is the transport's, not the parser's
    seeds.update({
        "invalid_json": b"{nope", "array": b"[1, 2, 3]", "nan": b'{"type": "camera", "fov": NaN}',
        "huge_number": b'{"type": "settings", "width": 1e999}', "deep": b"[" * 5000 + b"]" * 5000,
        "query": b"session=demo&token=0123456789abcdef", "query_twice": b"session=a&session=b",
        "origin_host": b"http://127.0.0.1:8080\n127.0.0.1:8080", "rebinding": b"http://evil.example:8080\nevil.example:8080",
        "v6_host": b"http://[::1]:8080\n[::1]:8080", "not_utf8": b'{"type": "hello", "client": "\xff\xfe"}',
    })
    return seeds


def delta_seeds():
    seeds = {f.stem: f.read_bytes() for f in sorted((ROOT / "proto" / "vectors").glob("*.bin"))
             if not f.name.startswith("handshake_")}
    header = lambda enc, w, h, tile, n: struct.pack("<4sBBHIIddIIdIII", b"FLD2", enc, 0, tile, 1, 0, 0.0, 0.0, 0, 0, 0.0, w, h, n)
    # A zstd frame header claiming 4 GiB in a few bytes, and a grid of 2^32 one-pixel tiles.
    seeds["zstd_claims_4gib"] = header(1, 65536, 65536, 1, 1) + struct.pack("<I", 0) + \
        b"\x28\xb5\x2f\xfd\xa0\x00\x00\x00\x00\x01\x00\x00"
    seeds["tiles_overflow"] = header(0, 65536, 65536, 1, 0)
    # Geometry: a length past the message, and 255 cameras for one tile of one pixel.
    geometry = lambda length: struct.pack("<4sBBHIIddIIdIII", b"FLD2", 0, 1, 16, 1, 0, 0.0, 0.0, 0, length, 0.0, 1, 1, 1)
    seeds["geometry_longer_than_the_message"] = geometry(0xFFFFFFFF) + struct.pack("<I", 0) + b"\x00" * 8
    # Found by fuzz_delta: a geometry section for zero pixels (an empty depth array).
    seeds["geometry_of_no_pixels"] = struct.pack("<4sBBHIIddIIdIII", b"FLD2", 0, 1, 16, 1, 0, 0.0, 0.0, 0, 4, 0.0, 1, 1,
                                                 0) + struct.pack("<I", 0)
    seeds["geometry_255_cameras"] = geometry(4 + 48 * 255 + 5) + struct.pack("<I", 0) + struct.pack("<I", 255) + \
        b"\x00" * (48 * 255) + struct.pack("<f", 1.0) + b"\xfe" + b"\x01\x02\x03"
    # Compact geometry (PROTOCOL.md, "Geometry"): no cameras, scale 1, then a zstd frame header
    # claiming 4 GiB of content for one pixel, and a frame of runs naming an unknown kind.
    seeds["geometry_frame_claims_4gib"] = geometry(4 + 4 + 12) + struct.pack("<I", 0) + struct.pack("<I", 0) + \
        struct.pack("<f", 1.0) + b"\x28\xb5\x2f\xfd\xa0\x00\x00\x00\x00\x01\x00\x00"
    import zstandard
    bad_kind = zstandard.ZstdCompressor(level=1).compress(b"\x00\x00" + bytes([255, 7, 1, 0]))
    seeds["geometry_run_of_unknown_kind"] = geometry(4 + 4 + len(bad_kind)) + struct.pack("<I", 0) + \
        struct.pack("<I", 0) + struct.pack("<f", 1.0) + bad_kind
    return seeds


def scene_seeds():
    seeds = {}
    for f in sorted((ROOT / "scenes").glob("*.json")):
        seeds[f"scene_{f.stem}"] = bytes([SCENE]) + f.read_bytes()
    for name, (file, data) in MESH_FILES.items():
        seeds[name] = bytes([PLY if file.endswith(".ply") else OBJ]) + data
    seeds["ply_good"] = bytes([PLY]) + MESH_FILES["ply_index_out_of_range"][1].replace(b"3 0 1 7", b"3 0 1 2")
    seeds["obj_good"] = bytes([OBJ]) + b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    for name, data in SPHERE_SET_FILES.items():
        seeds[name] = bytes([SPHERES]) + data
    seeds["spheres_good"] = bytes([SPHERES]) + b"FLSPHR01" + struct.pack("<Q4f", 1, 0, 0, 0, 1)
    seeds["bpt_good"] = bytes([BPT]) + ("1\n3 3\n" + "".join(f"{i % 4} {i // 4} {(i % 3) * 0.1}\n" for i in range(16))).encode()
    seeds["bpt_huge_count"] = bytes([BPT]) + b"1000000\n3 3\n0 0 0\n"
    nurbs = {"surfaces": [{"degree_u": 1, "degree_v": 1, "n_u": 2, "n_v": 2, "knots_u": [0, 0, 1, 1],
                           "knots_v": [0, 0, 1, 1], "weights": [1, 1, 1, 1],
                           "control_points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]}]}
    seeds["nurbs_good"] = bytes([NURBS]) + json.dumps(nurbs).encode()
    for name, data in IMAGE_FILES.items():
        seeds[name] = bytes([PNG]) + data
    camera = {"eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 40, "time": 0.5}
    seeds["camera_path_good"] = bytes([CAMERA_PATH]) + json.dumps({"cameras": [camera, camera]}).encode()
    seeds["camera_path_eye_is_look_at"] = bytes([CAMERA_PATH]) + json.dumps(
        {"cameras": [{**camera, "look_at": camera["eye"]}]}).encode()
    nrrd = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 3 3\nencoding: raw\n\n"
    seeds["nrrd_good"] = bytes([NRRD]) + nrrd + bytes(range(0, 27 * 9, 9))
    seeds["nrrd_big_endian_float"] = bytes([NRRD]) + b"NRRD0005\ntype: float\ndimension: 3\nsizes: 2 2 2\n" \
        b"spacings: 1 1 nan\nencoding: raw\nendian: big\n\n" + b"".join(struct.pack(">f", i * 0.5) for i in range(8))
    seeds["nrrd_data_file_elsewhere"] = bytes([NRRD]) + nrrd.replace(b"\n\n", b"\ndata file: ../../etc/passwd\n")
    seeds["nrrd_short"] = bytes([NRRD]) + nrrd + b"\x01\x02"
    seeds["nrrd_gzip"] = bytes([NRRD]) + nrrd.replace(b"raw", b"gzip")
    seeds["nrrd_constant"] = bytes([NRRD]) + nrrd + bytes(27)
    seeds["raw_good"] = bytes([RAW_VOLUME]) + b"".join(struct.pack("<H", i * 97 % 65536) for i in range(64))
    seeds["raw_nan_free_odd_length"] = bytes([RAW_VOLUME]) + bytes(127)
    seeds.update(model_seeds())
    return seeds


def model_seeds():
    """glTF, GLB and MTL inputs (formats/model_file): a good one of each and the cases the
    model tests refuse."""
    positions = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    gltf = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
            "nodes": [{"name": "t", "mesh": 0, "translation": [1, 0, 0]}, {"name": "c", "camera": 0}],
            "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
            "buffers": [{"uri": "data:application/octet-stream;base64," + base64.b64encode(positions).decode(),
                         "byteLength": 36}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
            "materials": [{"name": "m", "emissiveFactor": [1, 0.5, 0.2],
                           "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}}]}
    text = json.dumps(gltf).encode()
    seeds = {"gltf_good": bytes([GLTF]) + text}
    seeds["gltf_truncated"] = bytes([GLTF]) + text[:len(text) // 2]
    seeds["gltf_index_past_the_buffer"] = bytes([GLTF]) + text.replace(b'"count": 3', b'"count": 3000000')
    seeds["gltf_texture_outside"] = bytes([GLTF]) + json.dumps({**gltf, "images": [{"uri": "../../etc/passwd"}],
        "textures": [{"source": 0}], "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]}).encode()
    seeds["gltf_deep_nodes"] = bytes([GLTF]) + json.dumps({**gltf, "scenes": [{"nodes": [0]}], "nodes":
        [{"children": [i + 1]} for i in range(200)] + [{"mesh": 0}]}).encode()
    chunk = text + b" " * (-len(text) % 4)
    glb = struct.pack("<III", 0x46546C67, 2, 20 + len(chunk)) + struct.pack("<II", len(chunk), 0x4E4F534A) + chunk
    seeds["glb_good"] = bytes([GLB]) + glb
    seeds["glb_truncated"] = bytes([GLB]) + glb[:40]
    seeds["glb_length_lies"] = bytes([GLB]) + glb[:8] + struct.pack("<I", 1 << 30) + glb[12:]
    seeds["mtl_good"] = bytes([MTL]) + b"newmtl a\nKd 0.6 0.1 0.1\nKs 0.5 0.5 0.5\nNs 50\nillum 3\n" \
        b"newmtl b\nKe 17 12 4\nmap_Kd missing.png\n"
    seeds["mtl_glass"] = bytes([MTL]) + b"newmtl a\nNi 1e30\nd 0.2\nillum 7\nnewmtl b\nKd nan inf -1\n"
    return seeds


def main():
    for target, seeds in (("fuzz_client_message", client_message_seeds()), ("fuzz_delta", delta_seeds()),
                          ("fuzz_scene", scene_seeds())):
        folder = CORPUS / target
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for name, data in seeds.items():
            (folder / name).write_bytes(data)
        print(f"{target}: {len(seeds)} seeds")


if __name__ == "__main__":
    main()
