"""Where the light's edges fall: the pixel offset (rows, columns) between two renders of
cornell-spheres, by the RMSE of one against the other shifted by -2..2 pixels, and the
light's top edge (row where its coverage begins, from the coverage of the edge row).

    python3 bench/peers/luxcore/alignment.py A.pfm REFERENCE.pfm
"""

import sys

import numpy as np

sys.path.insert(0, __import__("os").path.dirname(__file__))
import imgio  # noqa: E402


def _edge(lines, radiance):
    """Median over the lines of where the light begins: the first pixel covered by more
    than 10 % (noise on the ceiling stays far below 1.7), less its covered fraction."""
    out = []
    for line in lines:
        cov = np.clip(line / radiance, 0, 1)
        i = int(np.argmax(cov > 0.1))
        out.append(i + 1 - cov[i])
    return float(np.median(out))


def top_edge(img, radiance=17.0):
    return _edge(img[:40, 120:136, 0].T, radiance)


def left_edge(img, radiance=17.0):
    return _edge(img[22:28, :, 0], radiance)


def main():
    a, ref = imgio.read_pfm(sys.argv[1]), imgio.read_pfm(sys.argv[2])
    best = None
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            s = np.roll(np.roll(a, dy, 0), dx, 1)
            e = float(np.sqrt(np.mean(np.clip(s - ref, -5, 5)[4:-4, 4:-4] ** 2)))
            if best is None or e < best[0]:
                best = (e, dy, dx)
    print(f"best integer shift of A onto the reference: rows {best[1]}, columns {best[2]} (RMSE {best[0]:.4f})")
    print(f"light top edge: A {top_edge(a):.3f}, reference {top_edge(ref):.3f}; "
          f"left edge (rows 22..27): A {left_edge(a):.3f}, reference {left_edge(ref):.3f}")


if __name__ == "__main__":
    main()
