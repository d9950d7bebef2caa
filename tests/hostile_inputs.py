"""Hostile input files, as bytes: each once crashed, hung or over-allocated a loader. The CLI
tests feed them to `frameless render`, and tests/fuzz/make_corpus.py writes them into the fuzz
targets' seed corpora."""
import struct
import zlib


def ply_ascii(header_faces="3 0 1 2\n", vertices=3):
    body = "".join(f"{i} {i % 2} 0\n" for i in range(vertices))
    return (f"ply\nformat ascii 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            f"{body}{header_faces}").encode()


def png_header(width, height):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b"")


def sphere_set(records, count=None):
    data = b"".join(struct.pack("<4f", *r) for r in records)
    return b"FLSPHR01" + struct.pack("<Q", len(records) if count is None else count) + data


# name -> (file name, bytes, how the scene uses it)
MESH_FILES = {
    "ply_index_out_of_range": ("bad.ply", ply_ascii("3 0 1 7\n")),
    "ply_index_huge": ("bad.ply", ply_ascii("3 0 1 4000000000\n")),
    "ply_binary_header_ascii_body": ("bad.ply", ply_ascii().replace(b"format ascii 1.0", b"format binary_little_endian 1.0")),
    "ply_cut_in_header": ("bad.ply", ply_ascii()[:40]),
    "obj_index_out_of_range": ("bad.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
    "obj_huge_coordinate": ("bad.obj", b"v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n"),
}
SPHERE_SET_FILES = {
    "sphere_at_1e38": sphere_set([(1e38, 0, 0, 1)]),
    "sphere_radius_1e38": sphere_set([(0, 0, 0, 1e38)]),
    "sphere_count_wraps": sphere_set([(0, 0, 0, 1)], count=2**60 + 1),
    "sphere_count_short": sphere_set([(0, 0, 0, 1)], count=2),
    "sphere_header_only": b"FLSPHR01",
}
IMAGE_FILES = {
    "png_30000_square": png_header(30000, 30000),
    "png_zero_size": png_header(0, 0),
}
