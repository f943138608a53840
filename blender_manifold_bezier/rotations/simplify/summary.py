"""The plain data of Simplify Rotations: what `plan` read, what `compute` found, what `write` wrote, and the report.
Numpy only (no bpy): the Blender handles that `write` needs ride along on the OwnerPlan, untouched until then."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ChannelPlan:
    """One F-curve index of a property: written, or kept as it is (``kept``: why, e.g. "locked")."""

    data_path: str
    index: int
    keys_before: int = 0
    kept: str = ""


@dataclass
class OwnerPlan:
    """One owner (object or pose bone) as read.

    key_frames (n,): the union of its channels' key frames; samples (M,): the check times (every frame, four
    sub-frames between frames, and the key frames); rotation (M, c): the values Blender plays there, per channel of
    the rotation mode; location (M, 3) or None (only with include_location); channels: a ChannelPlan per rotation
    channel, then per location channel; cyclic: its rotation curves carry a Cycles modifier."""

    label: str
    rotation_mode: str
    group_name: str
    key_frames: np.ndarray
    samples: np.ndarray
    rotation: np.ndarray
    channels: list
    location: np.ndarray = None
    cyclic: bool = False
    smoothed_handles: bool = False  # automatic handles smoothed over the whole curve (see compute.BENT_REACH)
    owner: object = None
    action: object = None
    slot_identifier: object = None
    sharing_ids: list = field(default_factory=list)
    result: object = None  # OwnerResult, filled by compute

    @property
    def keys_before(self):
        return sum(channel.keys_before for channel in self.channels if not channel.kept)


@dataclass
class ChannelKeys:
    """The keys to write on one F-curve: frames, values (k,); left and right handles (k, 2) as (frame, value);
    aligned (k,): both handles on one line (Blender's Aligned), else Free."""

    data_path: str
    index: int
    frames: np.ndarray
    values: np.ndarray
    left: np.ndarray
    right: np.ndarray
    aligned: np.ndarray


@dataclass
class OwnerResult:
    """What compute found for one owner: the keys per written channel; the angular error as played (radians) at
    the check times, max and RMS; the same for location (scene units, None without); the notes."""

    channels: list
    key_frames: np.ndarray
    max_error: float
    rms_error: float
    max_location_error: float = None
    rms_location_error: float = None
    free_keys: int = 0
    failed_segments: int = 0
    samples: int = 0

    @property
    def keys_after(self):
        return sum(len(channel.frames) for channel in self.channels)


@dataclass
class SimplifySummary:
    """What was done, for the report."""

    settings: object  # SimplifySettings
    plans: list = field(default_factory=list)
    skipped: list = field(default_factory=list)  # (label, reason)
    notes: list = field(default_factory=list)
    new_actions: list = field(default_factory=list)  # (original name, new name)
    channels_written: int = 0
    keys_written: int = 0

    @property
    def keys_before(self):
        return sum(plan.keys_before for plan in self.plans)

    @property
    def keys_after(self):
        return sum(plan.result.keys_after for plan in self.plans)

    def max_error(self):
        """(radians, owner label) of the largest angular error as played."""
        best = (0.0, "")
        for plan in self.plans:
            if plan.result.max_error >= best[0]:
                best = (plan.result.max_error, plan.label)
        return best

    def rms_error(self):
        """RMS angular error (radians) over every check time of every owner."""
        total = sum(plan.result.rms_error ** 2 * plan.result.samples for plan in self.plans)
        count = sum(plan.result.samples for plan in self.plans)
        return float(np.sqrt(total / count)) if count else 0.0

    def lines(self):
        """Report lines, most important first."""
        s = self.settings
        before, after = self.keys_before, self.keys_after
        what = f"{len(self.plans)} rotation{'s' if len(self.plans) != 1 else ''}"
        ratio = f" ({before / after:.3g}× fewer)" if after else ""
        lines = [f"Simplified {what}: {before} → {after} keys{ratio} on {self.channels_written} channels"]
        worst, label = self.max_error()
        line = (f"Angular error as played: max {np.degrees(worst):.4g}°, RMS {np.degrees(self.rms_error()):.3g}° "
                f"(tolerance {np.degrees(s.tolerance):.4g}°)")
        if label and len(self.plans) > 1:
            line += f"; max on {label}"
        lines.append(line)
        location = [plan.result for plan in self.plans if plan.result.max_location_error is not None]
        if location:
            worst_location = max(r.max_location_error for r in location)
            count = sum(r.samples for r in location)
            rms = np.sqrt(sum(r.rms_location_error ** 2 * r.samples for r in location) / count)
            lines.append(f"Location error as played: max {worst_location:.4g}, RMS {rms:.3g} "
                         f"(tolerance {s.location_tolerance:.4g})")
        free = sum(plan.result.free_keys for plan in self.plans)
        if free:
            lines.append(f"{free} key{'s' if free != 1 else ''} kept free handles (aligning them would have broken "
                         "the tolerance); the others have aligned handles")
        failed = sum(plan.result.failed_segments for plan in self.plans)
        if failed:
            lines.append(f"{failed} single-frame segment{'s' if failed != 1 else ''} could not keep the tolerance")
        for original, new in self.new_actions:
            lines.append(f"New action {new!r}; the original {original!r} is kept (fake user)")
        lines.extend(self.notes)
        lines.extend(f"Skipped {label}: {reason}" for label, reason in self.skipped)
        return lines

    def rows(self):
        """A table: a header row, then one row per owner (owner, mode, keys before, keys after, max °, RMS °)."""
        rows = [("owner", "mode", "keys before", "keys after", "max err °", "rms err °")]
        for plan in self.plans:
            r = plan.result
            rows.append((plan.label, plan.rotation_mode, str(plan.keys_before), str(r.keys_after),
                         f"{np.degrees(r.max_error):.4g}", f"{np.degrees(r.rms_error):.3g}"))
        return rows
