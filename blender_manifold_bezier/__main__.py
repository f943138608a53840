"""``python -m blender_manifold_bezier COMMAND ...``: the headless command line (see cli.py)."""

import sys

from .cli import main

sys.exit(main())
