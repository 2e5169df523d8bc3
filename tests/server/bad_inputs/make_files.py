#!/usr/bin/env python3
"""Writes the binary files of files/ (python3 standard library only).

The text files there are hand-written; these are easier made than typed:
each is a small, well-formed container holding one thing that is wrong.
Re-running rewrites them byte for byte.
"""
import os
import struct
import zipfile
import zlib

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "files")


def npy(dtype, shape, data):
    """A version-1.0 .npy: magic, header padded to 64 bytes, raw data."""
    dims = ", ".join("%d" % s for s in shape) + ("," if len(shape) == 1 else "")
    header = "{'descr': '%s', 'fortran_order': False, 'shape': (%s), }" % (dtype, dims)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + data


def write_npz(name, arrays):
    with zipfile.ZipFile(os.path.join(HERE, name), "w", zipfile.ZIP_STORED) as z:
        for key, value in arrays:
            info = zipfile.ZipInfo(key + ".npy", date_time=(2026, 12, 17, 0, 0, 0))
            z.writestr(info, value)


def floats(values):
    return struct.pack("<%df" % len(values), *values)


def main():
    points = floats([0.1 * i for i in range(12)])  # 4 points.
    # counts that overflow int64 when summed: 2^62 + 2^62 + ... (the reader
    # used to add them up and abort).
    write_npz("counts_overflow.npz", [
        ("points", npy("<f4", (4, 3), points)),
        ("counts", npy("<i8", (3,), struct.pack("<3q", 2, 2**62, 2**62))),
    ])
    # A valid point-cloud archive whose first member's CRC-32 is wrong.
    good = os.path.join(HERE, "bad_crc.npz")
    write_npz("bad_crc.npz", [("points", npy("<f4", (1, 4, 3), points))])
    raw = bytearray(open(good, "rb").read())
    crc = zlib.crc32(npy("<f4", (1, 4, 3), points)).to_bytes(4, "little")
    at = raw.find(crc)
    while at >= 0:  # Local header and central directory both hold it.
        raw[at] ^= 0xFF
        at = raw.find(crc, at + 1)
    open(good, "wb").write(bytes(raw))
    # A BodyMotion-like archive without "poses" (motionprior-encode-file
    # used to say "file not found").
    write_npz("no_poses.npz", [
        ("trans", npy("<f4", (2, 3), floats([0.0] * 6))),
        ("mocap_framerate", npy("<f8", (), struct.pack("<d", 30.0))),
    ])
    # Binary PLY claiming 4e9 vertices with 12 bytes of data.
    os.makedirs(os.path.join(HERE, "ply_binary_4e9"), exist_ok=True)
    with open(os.path.join(HERE, "ply_binary_4e9", "000.ply"), "wb") as f:
        f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
                b"property float x\nproperty float y\nproperty float z\nend_header\n" + floats([0.0, 1.0, 0.0]))


if __name__ == "__main__":
    main()
