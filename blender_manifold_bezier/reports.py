"""The report lines of each operator's last run, shown in the sidebar panels.

They describe the scene as that run left it, so an undo, a redo or loading a file clears them (a redo from the F9
panel runs the operator again, which reports anew)."""

import bpy
from bpy.app.handlers import persistent

_lines = {}  # operator bl_idname -> report lines, in the order the operators last ran


def _key(operator_id):
    """The Python form of an operator id: an operator's own ``self.bl_idname`` reads MANIFOLD_BEZIER_OT_name at run
    time, its class attribute manifold_bezier.name."""
    prefix, sep, name = operator_id.partition("_OT_")
    return f"{prefix.lower()}.{name}" if sep else operator_id


def put(operator_id, lines):
    key = _key(operator_id)
    _lines.pop(key, None)
    _lines[key] = list(lines)


def get(operator_id):
    return _lines.get(_key(operator_id), [])


def all_lines(operator_ids):
    """The lines of the given operators' last runs, oldest run first."""
    keys = {_key(op_id) for op_id in operator_ids}
    return [line for key, lines in _lines.items() if key in keys for line in lines]


@persistent
def _clear(*_args):
    _lines.clear()


def _handler_lists():
    handlers = bpy.app.handlers
    return (handlers.undo_post, handlers.redo_post, handlers.load_post)


def register():
    for handlers in _handler_lists():
        if _clear not in handlers:
            handlers.append(_clear)


def unregister():
    for handlers in _handler_lists():
        if _clear in handlers:
            handlers.remove(_clear)
    _lines.clear()
