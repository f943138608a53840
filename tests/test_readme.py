"""The README's code examples run (numpy only)."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def _python_blocks(section):
    text = README.read_text(encoding="utf-8")
    match = re.search(rf"^## {re.escape(section)}\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert match, f"README has no section {section!r}"
    return re.findall(r"```python\n(.*?)```", match.group(1), flags=re.S)


def test_core_library_example_runs():
    (block,) = _python_blocks("Core library")
    namespace = {}
    exec(compile(block, "README.md (Core library)", "exec"), namespace)
    spline, smooth = namespace["spline"], namespace["smooth"]
    assert spline(1.25).shape == (3,)
    assert np.isclose(np.linalg.norm(spline(1.25)), 1.0)
    assert spline(np.linspace(0.0, 3.0, 7)).shape == (7, 3)
    assert abs(np.dot(spline.derivative(1.25), spline(1.25))) < 1e-9  # tangent at the point
    assert spline.control_points.shape == (3, 4, 3)
    assert smooth(np.arange(0.0, 31.0)).shape == (31, 4)
    rig = namespace["rig"]
    assert rig(np.arange(0.0, 31.0)).shape == (3, 31, 4)
    assert np.allclose(rig(np.arange(0.0, 31.0))[0], smooth(np.arange(0.0, 31.0)), atol=1e-12)  # track 0 alone
    about_x = rig(np.arange(0.0, 31.0))[1]
    assert np.allclose(about_x[:, 2:], 0.0, atol=1e-12)  # a rotation about x stays about x


def test_surfaces_example_runs():
    (block,) = _python_blocks("Surfaces")
    namespace = {}
    exec(compile(block, "README.md (Surfaces)", "exec"), namespace)
    grid, surface, optimal = namespace["grid"], namespace["surface"], namespace["optimal"]
    assert grid.shape == (5, 7, 3)
    assert np.allclose(surface(2.0, 3.0), grid[2, 3], atol=1e-12)  # it interpolates every node
    dense = surface(np.linspace(0, 4, 41)[:, None], np.linspace(0, 6, 61)[None, :])
    assert dense.shape == (41, 61, 3)
    assert np.allclose(np.linalg.norm(dense, axis=-1), 1.0)
    assert surface.control_points.shape == (13, 19, 3)
    assert optimal.energy <= surface.energy
