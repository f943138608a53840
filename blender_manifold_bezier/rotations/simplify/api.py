"""Simplify Rotations for scripts: the owners are given explicitly (no selection, no context, any mode).

    import bpy
    from bl_ext.user_default.manifold_bezier.rotations.simplify import api

    summary = api.simplify_rotations(bones={bpy.data.objects["Rig"]: ["Spine", "Neck"]}, tolerance=0.002)
    print("\\n".join(summary.lines()))

The keywords are the options of `SimplifySettings` (rotations.simplify.settings), with the panel's defaults. Bad
input raises FitError (a ValueError) and changes nothing; the operator and the command line are thin shells over
this.
"""

from ..owners import find_owners, owners_from
from ..settings import FitError
from .compute import compute
from .plan import plan
from .settings import SimplifySettings, settings_from
from .summary import SimplifySummary
from .write import write

__all__ = ["FitError", "SimplifySettings", "SimplifySummary", "find_owners", "simplify_owners", "simplify_rotations"]


def simplify_rotations(objects=(), bones=None, *, progress=None, **settings) -> SimplifySummary:
    """Simplify the rotation keys of ``objects`` (bpy Objects: their own rotation) and ``bones`` ({armature Object:
    bone names or PoseBones}, or an iterable of PoseBones), each in its own rotation mode.

    ``settings``: SimplifySettings options by name (unknown names raise TypeError listing the known ones);
    ``progress(done, total)`` is called as the search advances (candidate key frames passed, of every owner's).
    Returns the SimplifySummary (``lines()`` for the
    report, ``rows()`` for a table). Raises FitError, with nothing changed, for bad input."""
    return simplify_owners(owners_from(objects, bones), settings_from(**settings), progress=progress)


def simplify_owners(owners, settings, *, progress=None):
    """The route itself, for a list of `owners.Owner` and a SimplifySettings: plan (read and check, nothing
    changed), compute (numpy only), write."""
    summary = plan(owners, settings)
    compute(summary, progress)
    return write(summary)
