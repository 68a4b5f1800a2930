"""Noise of two renderers at equal samples, from two independent renders each.

For renders a1, a2 (one renderer, two seeds) and b1, b2 (the other), the
per-pixel variance of one render is estimated by (x1 - x2)^2 / 2 (E[(x1 - x2)^2]
= 2 Var). Printed: the mean over pixels and channels of that variance, and of
the relative one, variance / (ref^2 + 0.01) with ref the mean of all four
renders, for each renderer; and the ratio B / A of each. With the render times,
time x variance compares the renderers at equal noise.

Runs under Blender's Python (it reads OpenEXR and has numpy):
  blender -b --factory-startup -P scripts/reference/noise_ratio.py -- A1.exr A2.exr B1.exr B2.exr
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cycles_reference import load_rgb  # noqa: E402  (the same EXR reader as the references)


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 4:
        print("noise_ratio.py: expected four images: A1 A2 B1 B2", file=sys.stderr)
        sys.exit(2)
    a1, a2, b1, b2 = (load_rgb(p) for p in argv)
    if not (a1.shape == a2.shape == b1.shape == b2.shape):
        print(f"noise_ratio.py: the images differ in size: {[x.shape for x in (a1, a2, b1, b2)]}", file=sys.stderr)
        sys.exit(2)
    ref = (a1 + a2 + b1 + b2) / 4
    var_a, var_b = (a1 - a2) ** 2 / 2, (b1 - b2) ** 2 / 2
    rel = ref ** 2 + 1e-2
    va, vb = var_a.mean(), var_b.mean()
    ra, rb = (var_a / rel).mean(), (var_b / rel).mean()
    h, w, _ = ref.shape
    print(f"noise_ratio: {w}x{h}; mean A {(a1 + a2).mean() / 2:.6f}, B {(b1 + b2).mean() / 2:.6f}")
    print(f"noise_ratio: variance A {va:.6e}, B {vb:.6e}, B/A {vb / va:.4f}")
    print(f"noise_ratio: relative variance A {ra:.6e}, B {rb:.6e}, B/A {rb / ra:.4f}")


if __name__ == "__main__":
    main()
