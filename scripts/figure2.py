"""The three examples of the founding paper's Figure 2, drawn from the surface core with matplotlib (Agg).

    .venv/bpy-5.0/bin/python scripts/figure2.py [--out docs/images]

Writes figure2_r3.png (a C¹ Bézier surface in R³: patches in alternating colours, data points, control points),
figure2_s2.png (a surface patch on the sphere through data points, with a smooth path on it) and figure2_so3.png
(orientations of a rigid body on a grid — the data — and the orientations of the interpolating SO(3) surface in
between). As in the paper: Karcher-mean (averaging) evaluation with the modified C¹ weights, optimal control points.
"""

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from blender_manifold_bezier.core import SO3, Euclidean, Sphere  # noqa: E402
from blender_manifold_bezier.core import quaternion as quat  # noqa: E402
from blender_manifold_bezier.core.surface import interpolate_surface  # noqa: E402

RED, GREEN, BLUE, YELLOW = "#d62728", "#2ca02c", "#1f77b4", "#f2c12e"


def _axes(figsize=(7, 6)):
    fig = plt.figure(figsize=figsize)
    ax = fig.add_subplot(projection="3d")
    return fig, ax


def figure_r3(path):
    """Left panel: a C¹ surface through a 4 × 4 grid of points in R³, each patch in its own colour."""
    i, j = np.meshgrid(np.arange(4.0), np.arange(4.0), indexing="ij")
    height = np.array([[0.0, 0.6, 0.9, 0.2], [0.5, 1.6, 1.3, 0.4], [0.3, 1.1, 1.8, 0.9], [-0.2, 0.3, 0.8, 0.5]])
    grid = np.stack((i, j, height), axis=-1)
    surface = interpolate_surface(Euclidean(3), grid, control="optimal")
    fig, ax = _axes()
    per = 16
    for a in range(3):
        for b in range(3):
            u = np.linspace(a, a + 1, per + 1)
            v = np.linspace(b, b + 1, per + 1)
            values = surface(u[:, None], v[None, :])
            colour = BLUE if (a + b) % 2 == 0 else YELLOW
            ax.plot_surface(values[..., 0], values[..., 1], values[..., 2], color=colour, alpha=0.8,
                            linewidth=0, shade=True, rstride=1, cstride=1)
    nodes = np.zeros(surface.control_points.shape[:2], dtype=bool)
    nodes[::3, ::3] = True
    inner = surface.control_points[~nodes]
    ax.scatter(*inner.T, color=GREEN, s=14, depthshade=False, label="control points")
    ax.scatter(*grid.reshape(-1, 3).T, color=RED, s=45, depthshade=False, label="data points")
    ax.set_title("C¹ Bézier surface in R³ (blue and yellow: its patches)")
    ax.legend(loc="upper left")
    ax.view_init(elev=28, azim=-50)
    ax.set_box_aspect((3, 3, 1.6))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sphere_point(lat, lon):
    return np.stack((np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)), axis=-1)


def figure_s2(path):
    """Middle panel: data points on S² interpolated by a C¹ surface patch, with a smooth 1-D path on it."""
    rng = np.random.default_rng(2)
    i, j = np.meshgrid(np.arange(4), np.arange(5), indexing="ij")
    lat = 0.3 * (i - 1.5) + 0.04 * rng.standard_normal(i.shape) + 0.05 * np.sin(1.7 * j)
    lon = 0.28 * (j - 2.0) + 0.04 * rng.standard_normal(j.shape)
    grid = _sphere_point(lat, lon)
    surface = interpolate_surface(Sphere(), grid, control="optimal")
    fig, ax = _axes()
    ax.computed_zorder = False  # draw in order: sphere, surface, path, points (all on the visible side)
    a, b = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 60), np.linspace(-np.pi / 2, np.pi / 2, 60), indexing="ij")
    ball = 0.99 * _sphere_point(a, b)  # the visible hemisphere (facing +x)
    ax.plot_surface(ball[..., 0], ball[..., 1], ball[..., 2], color="0.8", alpha=0.35, linewidth=0, shade=True)
    for k in np.linspace(-np.pi / 3, np.pi / 3, 5):  # a few parallels and meridians
        t = np.linspace(-np.pi / 2, np.pi / 2, 100)
        ax.plot(*_sphere_point(np.full_like(t, k), t).T * 0.995, color="0.6", linewidth=0.5)
        ax.plot(*_sphere_point(t, np.full_like(t, k)).T * 0.995, color="0.6", linewidth=0.5)
    u, v = np.linspace(0, 3, 49), np.linspace(0, 4, 65)
    values = surface(u[:, None], v[None, :]) * 1.002
    ax.plot_surface(values[..., 0], values[..., 1], values[..., 2], color="#ffd54a", alpha=0.9, linewidth=0,
                    shade=True, lightsource=matplotlib.colors.LightSource(azdeg=20, altdeg=30))
    for k in range(4):  # the patch borders
        ax.plot(*(surface(np.full_like(v, k), v) * 1.004).T, color="#b07a00", linewidth=0.7)
    for k in range(5):
        ax.plot(*(surface(u, np.full_like(u, k)) * 1.004).T, color="#b07a00", linewidth=0.7)
    t = np.linspace(0, 1, 300)
    curve = surface(3 * t, 2 + 1.6 * np.sin(2 * np.pi * t)) * 1.006
    ax.plot(*curve.T, color=BLUE, linewidth=2.5, label="a smooth path on the surface")
    ax.scatter(*(1.01 * grid.reshape(-1, 3)).T, color=RED, s=40, depthshade=False, label="data points")
    ax.set_title("C¹ Bézier surface on S²")
    ax.legend(loc="upper left")
    ax.view_init(elev=12, azim=8)
    ax.set_xlim(-1, 1), ax.set_ylim(-1, 1), ax.set_zlim(-1, 1)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _box_faces(centre, rotation, size):
    """A small 'truck' rotated by quaternion `rotation` at `centre`: a box long along its body x-axis (faces 0..5,
    face 1 is the front, +x) and a cab on top of its front half (faces 6..11)."""

    def box(lo, hi):
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        corners = quat.rotate(rotation, corners * size) + centre
        faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
        return [corners[list(f)] for f in faces]  # face 0: −x, face 1: +x (the front)

    return box((-1.0, -0.45, -0.25), (1.0, 0.45, 0.25)) + box((0.3, -0.4, 0.25), (1.0, 0.4, 0.6))


def figure_so3(path):
    """Right panel: orientations of a rigid body (red: data on a 3 × 4 grid) and the interpolating SO(3) surface
    (blue: orientations at intermediate parameters), each drawn at its (u, v) position in a plane."""
    i, j = np.meshgrid(np.arange(3), np.arange(4), indexing="ij")
    rng = np.random.default_rng(3)
    rotvec = np.stack((0.5 * (j - 1.5), 0.45 * (i - 1.0), 0.6 * np.sin(i + j)), axis=-1)
    rotvec += 0.1 * rng.standard_normal(rotvec.shape)
    grid = quat.from_rotvec(rotvec)
    surface = interpolate_surface(SO3(), grid, control="optimal")
    fig, ax = _axes((8, 6))
    per = 2  # samples per patch and direction: every half step
    u, v = np.linspace(0, 2, 2 * per + 1), np.linspace(0, 3, 3 * per + 1)
    values = surface(u[:, None], v[None, :])
    items = []  # (depth key, faces, colours)
    for a in range(len(u)):
        for b in range(len(v)):
            centre = np.array([v[b], u[a], 0.0])
            is_node = a % per == 0 and b % per == 0
            rotation = grid[a // per, b // per] if is_node else values[a, b]
            faces = _box_faces(centre, rotation, 0.2 if is_node else 0.14)
            body, cab = (RED, "#f08080") if is_node else (BLUE, "#9ecae1")
            colours = [body] * 6 + [cab] * 6
            colours[1] = "#400000" if is_node else "#08306b"  # the front of the body
            items.append((faces, colours))
    faces = [f for fs, _ in items for f in fs]
    colours = [c for _, cs in items for c in cs]
    ax.add_collection3d(Poly3DCollection(faces, facecolors=colours, edgecolor="k", linewidth=0.25))
    ax.set_xlim(-0.4, 3.4), ax.set_ylim(-0.4, 2.4), ax.set_zlim(-0.8, 0.8)
    ax.set_box_aspect((3.8, 2.8, 1.6))
    ax.set_xlabel("v"), ax.set_ylabel("u")
    ax.set_zticks([])
    ax.view_init(elev=40, azim=-60)
    ax.set_title("C¹ Bézier surface on SO(3): data orientations (red), the surface between them (blue)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, draw in (("r3", figure_r3), ("s2", figure_s2), ("so3", figure_so3)):
        path = args.out / f"figure2_{name}.png"
        draw(path)
        print(path)


if __name__ == "__main__":
    main()
