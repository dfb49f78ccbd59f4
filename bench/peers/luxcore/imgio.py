"""Float images for the LuxCore comparison: PFM read/write, an sRGB PNG for looking at, and
the error measures of docs/compare.md. numpy only (no Mitsuba in the LuxCore process)."""

import struct
import zlib

import numpy as np

REL_MSE_EPS = 0.01  # docs/compare.md: relMSE = mean((a - b)^2 / (b^2 + 0.01))


def write_pfm(path, img):
    """HxWx3 image, row 0 at the top (PFM stores the bottom row first)."""
    img = np.ascontiguousarray(img, dtype="<f4")
    h, w, _ = img.shape
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode())
        f.write(img[::-1].tobytes())


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        ch = 3 if kind == b"PF" else 1
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    img = data.reshape(h, w, ch)[::-1].astype(np.float64)
    return np.repeat(img, 3, axis=2) if ch == 1 else img


def write_png(path, img, exposure=0.0):
    """sRGB-encoded 8-bit PNG of a linear image (clamped), for viewing only."""
    x = np.clip(np.asarray(img, np.float64) * 2.0**exposure, 0, 1)
    x = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    x = (x * 255 + 0.5).astype(np.uint8)
    h, w, _ = x.shape
    # PNG filter "Sub" on every row (difference to the pixel on the left): a third smaller.
    sub = x.astype(np.int16)
    sub[:, 1:] -= x[:, :-1].astype(np.int16)
    sub = (sub % 256).astype(np.uint8)
    raw = b"".join(b"\x01" + sub[r].tobytes() for r in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def channel_means(img):
    return [float(v) for v in np.asarray(img).reshape(-1, 3).mean(axis=0)]


def rel_mse(img, ref):
    return float(np.mean((img - ref) ** 2 / (ref**2 + REL_MSE_EPS)))


def mse(img, ref):
    return float(np.mean((img - ref) ** 2))
