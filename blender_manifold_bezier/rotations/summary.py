"""The plain data that flows through a bake: what `plan` read, what `compute` fitted, what `write` wrote, and the
report made of it. Numpy only (no bpy).

A plan holds arrays, never live F-curves: `compute` works on these alone. The Blender handles that `write` needs
(the owner, its action and slot) ride along on the OwnerPlan, untouched until then.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackPlan:
    """One vector property of one owner to fit (its rotation, or its location), as read from Blender.

    key_frames (n,): the union of the key frames of its channels; key_values (n, channels): what Blender plays there
    (each channel's own key where it has one); frames (k,): the bake frames (a grid at the step, plus every key
    frame inside it); existing_frames: per channel, the frames of its current keys (None: no F-curve), for keeping
    the keys outside the bake range. Rotations also carry reference (channels,): the played value at frames[0],
    whose winding the baked values continue; and played (k, channels): what Blender plays at the bake frames, read
    only when they are not the key frames (the "before" of the acceleration measure).

    The animator's rules, all optional: key_quaternions (n, 4): the keys as rotations when they do not come from
    channel values (a visual source); periodic: a closed loop whose last key closes it (cycles_to_add: channels
    that get a Cycles modifier so that every channel loops); weights (n,): smoothing weights, inf for pinned keys;
    joins: (channel slopes at frames[0], at frames[-1]) of the untouched animation to join C¹ (None: a free end);
    kept_handles: (start, end), per channel the (x, y) of the original key's outer handle at that end, kept so that
    nothing outside the span changes (None where there is none); locked (channels,) bool: channels that are never
    written, with locked_values {"frames", "between", "before", "after"} (what Blender plays for them there, see
    `fitting.Lock`); blend: (weights (k,), original values (k, channels)) easing the result from the original
    animation (weights 0) to the fit (1), with the same at "between", "before" and "after" times."""

    data_path: str
    key_frames: np.ndarray
    key_values: np.ndarray
    frames: np.ndarray
    existing_frames: list
    reference: np.ndarray = None
    played: np.ndarray = None
    result: object = None  # fitting.TrackResult, filled by compute
    key_quaternions: np.ndarray = None
    periodic: bool = False
    cycles_to_add: list = field(default_factory=list)
    weights: np.ndarray = None
    joins: tuple = (None, None)
    kept_handles: tuple = (None, None)
    locked: np.ndarray = None
    locked_values: dict = None
    blend: dict = None
    between_budget: int = None  # how many points between the baked keys are checked (fitting.between_times)
    unit_keys: np.ndarray = None  # (n, 4) the keys as unit quaternions, filled by compute (rotations)
    written: list = None  # per channel what write recorded of what is played (write.ChannelWrite.written)
    sparse: object = None  # sparse.SparseKeys (key style Sparse), filled by compute and measured after writing
    _between: tuple = None

    @property
    def on_keys(self):
        """Baked on exactly the key frames (motion capture baked every frame)."""
        return np.array_equal(self.frames, self.key_frames)

    def between(self):
        """(times, segment, s): the points checked between the bake frames (`fitting.between_times`), computed
        once."""
        if self._between is None:
            from .fitting import between_times  # (fitting imports nothing from here)

            self._between = between_times(self.frames, self.between_budget)
        return self._between

    @property
    def written_channels(self):
        """Indices of the channels that are written (all but the locked ones)."""
        count = self.key_values.shape[1]
        if self.locked is None:
            return list(range(count))
        return [index for index in range(count) if not self.locked[index]]


@dataclass
class OwnerPlan:
    """One owner (object or pose bone) to fit: its rotation track and, optionally, its location track.

    label, rotation_mode, group_name: what compute and the report need of the owner. owner, action,
    slot_identifier, sharing_ids: the Blender handles that write needs (sharing_ids: other IDs animated by the same
    F-curves, as (id, slot identifier), which get the new action too)."""

    label: str
    rotation_mode: str
    group_name: str
    rotation: TrackPlan
    location: TrackPlan = None
    accel_before: float = float("nan")
    accel_after: float = float("nan")
    spline: str = "natural"  # the spline fitted: "natural" or "optimal" (spline_choice.py)
    accel_natural: float = float("nan")  # optimal: the natural spline's mean square angular acceleration, to compare
    owner: object = None
    action: object = None
    slot_identifier: object = None
    sharing_ids: list = field(default_factory=list)


def _same(text):
    return text


class Message(str):
    """A report line or error whose value is its English text, kept with its template and values so that it can be
    translated first and formatted after: ``translate(template).format(**values)``."""

    def __new__(cls, template, **values):
        message = super().__new__(cls, template.format(**values))
        message.template, message.values = template, values
        return message

    def translated(self, translate):
        return translate(self.template).format(**self.values)


def translated(text, translate=None):
    """``text`` translated with ``translate`` when it is a `Message` (plain strings are returned as they are)."""
    if translate is None or not isinstance(text, Message):
        return text
    return text.translated(translate)


@dataclass
class FitSummary:
    """What was done, for the report: per-owner plans (with results), skipped owners and notes.

    The report's deviations are measured on what Blender plays after writing (`playback`): at the keys, the
    written keys against the original ones; between the baked keys, the written F-curves against the spline."""

    settings: object  # FitSettings
    plans: list = field(default_factory=list)
    skipped: list = field(default_factory=list)  # (label, reason)
    notes: list = field(default_factory=list)
    new_actions: list = field(default_factory=list)  # (original name, new name)
    kept: list = field(default_factory=list)  # (label, "data_path[index]", why): channels not written (locks)
    looped: list = field(default_factory=list)  # labels of the owners fitted as closed loops
    channels_written: int = 0
    keys_written: int = 0
    spline_reason: str = ""  # why owners were fitted with the natural spline (spline_choice.choose)

    @property
    def max_deviation(self):
        """(radians, owner label) of the largest rotation deviation from the keys, as Blender plays the written
        keys (the spline's own deviation where nothing was measured yet)."""
        best = (0.0, "")
        for plan in self.plans:
            value = _measured(plan.rotation.result.played_deviation, plan.rotation.result.max_deviation)
            if value >= best[0]:
                best = (value, plan.label)
        return best

    @property
    def max_between_deviation(self):
        """(radians, owner label) of the largest distance between what Blender plays between the baked keys and
        the spline; (nan, "") before anything was measured."""
        best = (float("nan"), "")
        for plan in self.plans:
            value = plan.rotation.result.between_deviation
            if np.isfinite(value) and not value < best[0]:
                best = (value, plan.label)
        return best

    @property
    def max_location_deviation(self):
        values = [_measured(plan.location.result.played_deviation, plan.location.result.max_deviation)
                  for plan in self.plans if plan.location is not None]
        return max(values) if values else None

    def mean_accelerations(self):
        """Mean over owners of the mean square angular acceleration, before and after, (rad/frame²)²."""
        before = [p.accel_before for p in self.plans if np.isfinite(p.accel_before)]
        after = [p.accel_after for p in self.plans if np.isfinite(p.accel_after)]
        return (float(np.mean(before)) if before else float("nan"), float(np.mean(after)) if after else float("nan"))

    def lines(self, translate=None):
        """Report lines, most important first. ``translate``: a function applied to each message template before
        its values are filled in (e.g. Blender's pgettext_rpt); none: English."""
        _ = translate or _same
        s = self.settings
        count = len(self.plans)
        if s.mode == "SMOOTH":
            head = _("Smoothed (cutoff {cutoff} frames) {count} rotations: wrote {keys} keys on {channels} channels") \
                if count != 1 else _("Smoothed (cutoff {cutoff} frames) 1 rotation: wrote {keys} keys on {channels} "
                                     "channels")
        else:
            head = _("Interpolated {count} rotations: wrote {keys} keys on {channels} channels") if count != 1 else \
                _("Interpolated 1 rotation: wrote {keys} keys on {channels} channels")
        # Sparse has no step: the keys go where the tolerance needs them.
        head += _(" (Sparse, tolerance {tolerance}°)") if s.key_style == "SPARSE" else _(", every {step} frames")
        lines = [head.format(cutoff=f"{s.cutoff_period:g}", count=count, keys=self.keys_written,
                             channels=self.channels_written, step=f"{s.step:g}",
                             tolerance=f"{np.degrees(s.tolerance):.4g}")]
        lines.extend(self._sparse_lines(_))
        deviation, label = self.max_deviation
        line = _("Max deviation from the keys: {degrees}° as played").format(degrees=f"{np.degrees(deviation):.4g}")
        if label and count > 1:
            line += " ({label})".format(label=label)
        between, between_label = self.max_between_deviation
        if np.isfinite(between):
            line += _("; between the baked keys {degrees}° from the spline").format(
                degrees=f"{np.degrees(between):.4g}")
            if between_label and count > 1 and between_label != label:
                line += " ({label})".format(label=between_label)
        location = self.max_location_deviation
        if location is not None:
            line += _("; location {distance}").format(distance=f"{location:.4g}")
        lines.append(line)
        before, after = self.mean_accelerations()
        lines.append(_("Mean square angular acceleration: {before} → {after} (rad/frame²)²").format(
            before=f"{before:.3e}", after=f"{after:.3e}") + self._spline_text(_))
        if self.looped:
            lines.append(_("Fitted as closed loops (C¹ at the seam, one period baked): {owners}").format(
                owners=", ".join(self.looped)))
        for original, new in self.new_actions:
            lines.append(_("New action {new!r}; the original {original!r} is kept (fake user)").format(
                new=new, original=original))
        for label, channel, why in self.kept:
            lines.append(_("Kept {owner}: {channel} ({why}), not written").format(owner=label, channel=channel,
                                                                                  why=_(why)))
        lines.extend(translated(note, translate) for note in self.notes)
        lines.extend(_("Skipped {owner}: {reason}").format(owner=label, reason=translated(reason, translate))
                     for label, reason in self.skipped)
        return lines

    def _spline_text(self, _):
        """Which spline was fitted: for the owners fitted with the optimal one, their mean square angular
        acceleration with the natural spline and with it; for the others, why they stayed natural."""
        optimal = [plan for plan in self.plans if plan.spline == "optimal" and np.isfinite(plan.accel_natural)
                   and np.isfinite(plan.accel_after)]
        natural = len(self.plans) - len(optimal)
        if not optimal:
            return _("; natural spline ({why})").format(why=_(self.spline_reason)) if self.spline_reason else ""
        before = float(np.mean([plan.accel_natural for plan in optimal]))
        after = float(np.mean([plan.accel_after for plan in optimal]))
        change = 100.0 * (1.0 - after / before) if before > 0.0 else 0.0
        text = _("; optimal spline ({owners}): natural {natural} → optimal {optimal} ({change} % "
                 "{direction})").format(owners=len(optimal) if len(self.plans) > 1 else optimal[0].label,
                                        natural=f"{before:.4g}", optimal=f"{after:.4g}",
                                        change=f"{abs(change):.2g}",
                                        direction=_("lower") if change >= 0.0 else _("higher"))
        if natural:
            text += _("; natural for {count} ({why})").format(count=natural, why=_(self.spline_reason))
        return text

    def _sparse_lines(self, _):
        """Sparse keys: the keys on the written rotation channels before and after, and the angle between what
        they play and the spline at every check time, max and RMS."""
        measured = [plan for plan in self.plans if plan.rotation.sparse is not None]
        if not measured:
            return []
        sparse = [plan.rotation.sparse for plan in measured]
        worst = max(measured, key=lambda plan: plan.rotation.sparse.max_error)
        squares = sum(k.rms_error ** 2 * len(k.samples) for k in sparse) / sum(len(k.samples) for k in sparse)
        line = _("Sparse keys: {before} → {after} on the rotation channels; from the spline as played: max {max}°, "
                 "RMS {rms}°").format(before=sum(k.keys_before for k in sparse),
                                      after=sum(k.keys_after for k in sparse),
                                      max=f"{np.degrees(worst.rotation.sparse.max_error):.4g}",
                                      rms=f"{np.degrees(np.sqrt(squares)):.4g}")
        if len(measured) > 1:
            line += " ({label})".format(label=worst.label)
        failed = sum(k.keys.failed_segments for k in sparse)
        if failed:  # not even half-frame keys keep the tolerance there
            line += _("; {count} segments could not keep the tolerance").format(count=failed)
        return [line]

    def rows(self):
        """A table of the fitted owners, as strings: a header row, then one row per owner (owner, rotation mode,
        keys baked per channel, max deviation from the keys and between them in degrees, mean square angular
        acceleration before and after)."""
        rows = [("owner", "mode", "keys", "max dev °", "between °", "acc² before", "acc² after")]
        for plan in self.plans:
            result = plan.rotation.result
            rows.append((
                plan.label, plan.rotation_mode, str(_baked_keys(plan.rotation)),
                f"{np.degrees(_measured(result.played_deviation, result.max_deviation)):.4g}",
                f"{np.degrees(result.between_deviation):.4g}", f"{plan.accel_before:.3e}", f"{plan.accel_after:.3e}",
            ))
        return rows

    def table(self):
        """`rows` as lines of left-aligned columns."""
        return format_table(self.rows())


def _baked_keys(track):
    """Keys written per channel: the bake frames, or the Sparse key frames."""
    return len(track.frames) if track.sparse is None else len(track.sparse.keys.key_frames)


def _measured(played, fallback):
    return played if np.isfinite(played) else fallback


def format_table(rows):
    """Lines of left-aligned columns, two spaces apart, for rows of strings (the first one a header)."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return ["  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip() for row in rows]
