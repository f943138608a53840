#!/usr/bin/env python3
"""Build the extension zip with Blender's own extension CLI (shipped inside the bpy wheel).

    python scripts/build_extension.py [--out-dir dist] [--stage-dir build/stage]

The repository root is not the extension source: the zip holds ``blender_manifest.toml`` plus the *contents* of
``blender_manifold_bezier/`` at its root. So this script assembles a staging directory (manifest + a copy of the
package without ``__pycache__``), validates it with ``blender_ext.py validate --valid-tags TAGS``, builds the zip
with ``build --valid-tags TAGS``, validates the zip, and prints its path on the last line.

The CLI and Blender's tag list are located under the running interpreter's ``bpy`` wheel (found with
``importlib.util.find_spec``; bpy itself is not imported). Run it with a venv from ``scripts/setup_env.sh``.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE_DIR = ROOT / "blender_manifold_bezier"
MANIFEST = ROOT / "blender_manifest.toml"
DEFAULT_OUT_DIR = ROOT / "dist"
DEFAULT_STAGE_DIR = ROOT / "build" / "stage"


class BuildError(RuntimeError):
    """The extension could not be built or did not validate."""


def find_blender_cli() -> tuple[Path, Path]:
    """Return (blender_ext.py, tags.py) from the bpy wheel of the running interpreter."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or spec.origin is None:
        raise BuildError(
            f"the bpy module is not installed for {sys.executable}; "
            "run this script with a venv from scripts/setup_env.sh (e.g. .venv/bpy-5.0/bin/python)"
        )
    bpy_dir = Path(spec.origin).parent
    clis = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    tags = sorted(bpy_dir.glob("*/scripts/modules/_bpy_internal/extensions/tags.py"))
    if len(clis) != 1 or len(tags) != 1:
        raise BuildError(
            f"expected exactly one blender_ext.py and one tags.py under {bpy_dir}, "
            f"found {[str(p) for p in clis]} and {[str(p) for p in tags]}"
        )
    return clis[0], tags[0]


def read_manifest(path: Path | None = None) -> dict:
    with open(path if path is not None else MANIFEST, "rb") as f:
        return tomllib.load(f)


def stage(stage_dir: Path) -> Path:
    """Fill stage_dir with the manifest and a copy of the package contents (no caches, no dotfiles)."""
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    shutil.copytree(
        PACKAGE_DIR,
        stage_dir,
        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", ".*", "*.blend1"),
    )
    shutil.copy2(MANIFEST, stage_dir / "blender_manifest.toml")
    return stage_dir


def _run_cli(cli: Path, args: list[str], what: str) -> None:
    proc = subprocess.run(
        [sys.executable, str(cli), *args], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        output = (proc.stdout + proc.stderr).strip()
        raise BuildError(f"{what} failed (blender_ext.py exit {proc.returncode}):\n{output}")


def build_extension(out_dir: Path | str = DEFAULT_OUT_DIR, *, stage_dir: Path | str | None = None) -> Path:
    """Stage, validate, build and re-validate the extension; return the path of the zip in out_dir."""
    out_dir = Path(out_dir).resolve()
    stage_dir = Path(stage_dir).resolve() if stage_dir is not None else DEFAULT_STAGE_DIR
    cli, tags = find_blender_cli()
    manifest = read_manifest()
    zip_path = out_dir / f"{manifest['id']}-{manifest['version']}.zip"

    stage(stage_dir)
    _run_cli(cli, ["validate", "--valid-tags", str(tags), str(stage_dir)], f"validating {stage_dir}")
    out_dir.mkdir(parents=True, exist_ok=True)
    if zip_path.exists():
        zip_path.unlink()
    _run_cli(
        cli,
        ["build", "--source-dir", str(stage_dir), "--output-filepath", str(zip_path), "--valid-tags", str(tags)],
        f"building {zip_path}",
    )
    if not zip_path.is_file():
        raise BuildError(f"blender_ext.py build reported success but {zip_path} does not exist")
    _run_cli(cli, ["validate", "--valid-tags", str(tags), str(zip_path)], f"validating {zip_path}")
    return zip_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR, help="where the zip goes (default: dist/)")
    parser.add_argument(
        "--stage-dir", type=Path, default=DEFAULT_STAGE_DIR, help="staging directory (default: build/stage/)"
    )
    args = parser.parse_args(argv)
    try:
        zip_path = build_extension(args.out_dir, stage_dir=args.stage_dir)
    except BuildError as exc:
        print(f"build_extension: error: {exc}", file=sys.stderr)
        return 1
    print(zip_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
