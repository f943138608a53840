"""The fit_rotations operator: selected objects (Object mode) or pose bones (Pose mode) -> rotation spline -> keys.

Thin: it gathers the owners and settings, runs the script API's route (rotations.api) and reports.
"""

import bpy

from .. import options, reports
from . import api, props
from .owners import owners_from_context
from .settings import NAMES, FitError, FitSettings
from .summary import translated


def poll_message(context):
    """Why Fit Rotations cannot run in ``context`` (a message for the disabled button), or "" when it can: Object or
    Pose mode, something selected, and (rotation keys as the source) something animated among it."""
    if context.mode not in {'OBJECT', 'POSE'}:
        return tip_("Switch to Object mode (objects) or Pose mode (bones)")
    if context.mode == 'POSE':
        bones = context.selected_pose_bones or []
        if not bones:
            return tip_("Select the pose bones to fit")
        if not any(_animated(bone.id_data, bone) for bone in bones):
            return tip_("None of the selected pose bones is animated (no action, NLA strip, driver or constraint)")
    else:
        objects = context.selected_objects or []
        if not objects:
            return tip_("Select the animated objects to fit")
        if not any(_animated(obj, obj) for obj in objects):
            return tip_("None of the selected objects is animated (no action, NLA strip, driver or constraint)")
    return ""


def _animated(id_data, struct):
    """Whether something animates the owner: keys (an action), NLA strips or drivers of its ID, or constraints
    (these three for a visual source)."""
    adt = id_data.animation_data
    if adt is not None and (adt.action is not None or len(adt.nla_tracks) or len(adt.drivers)):
        return True
    return len(struct.constraints) > 0


def _translator(name):
    translations = getattr(bpy.app, "translations", None)
    return getattr(translations, name, None) or (lambda text: text)


#: Translate first, format after (bpy.app.translations; identity where a Blender lacks one).
iface_ = _translator("pgettext_iface")
tip_ = _translator("pgettext_tip")
rpt_ = _translator("pgettext_rpt")


class _Progress:
    """The window manager's progress indicator, begun at the first report of progress (and again when a new phase
    reports a new total: sampling the frames of a visual source, then fitting)."""

    def __init__(self, window_manager):
        self.window_manager = window_manager
        self.started = False
        self.total = None

    def __call__(self, done, total):
        if total != self.total:
            if self.started:
                self.window_manager.progress_end()
            self.window_manager.progress_begin(0, total)
            self.started = True
            self.total = total
        self.window_manager.progress_update(done)

    def end(self):
        if self.started:
            self.window_manager.progress_end()


class MANIFOLD_BEZIER_OT_fit_rotations(bpy.types.Operator):
    """Fit a smooth C¹ rotation spline (on SO(3): unit, flip-free) through or near the rotation keys of the selected
    objects or pose bones and bake it into keys, in each one's own rotation mode"""

    bl_idname = "manifold_bezier.fit_rotations"
    bl_label = "Fit Rotations"
    bl_options = {'REGISTER', 'UNDO'}

    # SKIP_SAVE: the values come from the scene settings, not from the previous run.
    __annotations__ = options.bpy_annotations(FitSettings, options={'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        message = poll_message(context)
        if message:
            cls.poll_message_set(message)
            return False
        return True

    def _fill_from_scene(self, context):
        # Properties not given explicitly (script call, panel button) come from the scene settings; once set they
        # stay set, so redo (F9) re-runs with what the redo panel shows.
        settings = props.scene_settings(context.scene)
        for name in NAMES:
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(settings, name))

    def execute(self, context):
        self._fill_from_scene(context)
        owners = owners_from_context(context)
        progress = _Progress(context.window_manager)
        try:
            if not owners:
                raise FitError(tip_("Nothing selected: select animated objects (Object mode) or pose bones (Pose "
                                    "mode)"))
            summary = api.fit_owners(owners, options.from_source(FitSettings, self), scene=context.scene,
                                     progress=progress)
        except FitError as exc:
            reason = translated(exc.args[0], rpt_) if exc.args else str(exc)
            reports.put(self.bl_idname, [rpt_("Cancelled: {reason}").format(reason=reason)])
            self.report({'ERROR'}, reason)
            return {'CANCELLED'}
        finally:
            progress.end()
        lines = summary.lines(translate=rpt_)
        reports.put(self.bl_idname, lines)
        skipped = rpt_("Skipped {owner}: {reason}").split("{owner}")[0]
        for line in lines:
            level = 'WARNING' if line.startswith(skipped) else 'INFO'
            self.report({level}, line)
        return {'FINISHED'}

    def draw(self, context):
        draw_fit_rotation_settings(self.layout, self, context.scene)


def draw_fit_rotation_settings(layout, settings, scene):
    """The settings UI, shared by the redo panel (operator properties) and the sidebar (scene properties)."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    layout.prop(settings, "source")
    layout.row().prop(settings, "mode", expand=True)
    if settings.mode == 'SMOOTH':
        layout.prop(settings, "cutoff_period")
        fps = scene.render.fps / scene.render.fps_base
        layout.label(text=iface_("≈ {seconds} s at {fps} fps").format(seconds=f"{settings.cutoff_period / fps:.3g}",
                                                                      fps=f"{fps:.3g}"),
                     icon='INFO', translate=False)
        layout.prop(settings, "pin_key_type")
    layout.prop(settings, "tangents")
    row = layout.row()
    row.enabled = settings.tangents == "NATURAL"  # the optimal spline is the least-acceleration one: natural tangents
    row.prop(settings, "spline")
    layout.prop(settings, "cyclic")
    layout.prop(settings, "step")
    layout.prop(settings, "frame_range")
    if settings.frame_range == 'CUSTOM':
        column = layout.column(align=True)
        column.prop(settings, "frame_start")
        column.prop(settings, "frame_end")
    layout.prop(settings, "only_selected_keys")
    column = layout.column(align=True)
    column.prop(settings, "blend_in")
    column.prop(settings, "blend_out")
    layout.prop(settings, "key_style")
    if settings.key_style == 'SPARSE':
        layout.prop(settings, "tolerance")
    layout.prop(settings, "include_location")
    layout.prop(settings, "target")


classes = (MANIFOLD_BEZIER_OT_fit_rotations,)
register, unregister = bpy.utils.register_classes_factory(classes)
