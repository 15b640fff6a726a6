"""An armature's action as BVH frames, and BVH frames back as an action on the same armature.

The BVH convention used here is the usual one for a rest pose with identity rotations, in the
usual BVH axes (Y up, Z forward: the inverse of what Blender's BVH importer converts, so a clip
imported with it goes back to its own axes): every joint's rest frame is aligned with those
axes, its OFFSET is its bone's head relative to the parent's head, and its rotation is the
bone's pose rotation seen in those axes. With `rest` the bone's rest orientation in BVH axes
(world rotation of the armature, then bone.matrix_local) and B its pose-basis rotation (what
an action's curves animate), that rotation is

    L = rest @ B @ rest^-1          and back:  B = rest^-1 @ L @ rest

which needs no parent chain (the parents' terms cancel), so the conversion is exact both ways
on any rig, whatever its bone rolls or object transform. Position channels: the root's, and
those of bones not connected to their parent whose location the action animates; the value
is offset + scale * rest @ location (the head relative to the parent's head in the parent's
BVH frame; for the root, in world space), in the scene's units times the object's scale.

The action's own curves are read (fcurve.evaluate), so constraints, drivers and NLA strips do
not take part; bone scale is not sent.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import bpy
from bpy_extras.io_utils import axis_conversion
from mathutils import Euler, Matrix, Quaternion, Vector

# Rz @ Ry @ Rx, which is what Blender calls an 'XYZ' Euler (X applied first).
ROTATION_CHANNELS = ["Zrotation", "Yrotation", "Xrotation"]
POSITION_CHANNELS = ["Xposition", "Yposition", "Zposition"]
_AXIS = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
# Blender's world (Z up, -Y forward) to BVH axes (Y up, Z forward): the inverse of the matrix
# Blender's BVH importer applies by default (axis_forward='-Z', axis_up='Y').
BLENDER_TO_BVH = axis_conversion(from_forward="-Z", from_up="Y").to_4x4().inverted()
# Scene frame rates within this fraction of the model's are the model's (a BVH's "Frame Time:
# 0.0333333" imports as 30.00003 frames/s): one output frame per scene frame.
SAME_RATE = 1e-3


@dataclasses.dataclass
class RigJoint:
    """One bone as a BVH joint: its place in the hierarchy and the rest data the math needs."""
    bone: str                 # the bone's name (the BVH joint's name)
    parent: int               # index of the parent joint, -1 for the root
    rest: Matrix              # 3x3 rest orientation in BVH axes (object rotation @ bone.matrix_local)
    offset: Vector            # BVH OFFSET: head minus the parent's head at rest (the root: its head)
    scale: float              # the object's (uniform) scale: bone locations to BVH units
    end_site: Optional[Vector]  # tail minus head for a leaf, else None
    has_position: bool        # carries Xposition Yposition Zposition channels

    @property
    def channels(self) -> List[str]:
        return (POSITION_CHANNELS if self.has_position else []) + ROTATION_CHANNELS


class ArmatureError(ValueError):
    """An armature or action that cannot be sent: the message says what is missing."""


def _path(bone: str, prop: str) -> str:
    return f'pose.bones["{bpy.utils.escape_identifier(bone)}"].{prop}'


def _curves(action: bpy.types.Action) -> Dict[Tuple[str, int], bpy.types.FCurve]:
    return {(c.data_path, c.array_index): c for c in action.fcurves}


def rig_joints(armature: bpy.types.Object, action: bpy.types.Action) -> Tuple[List[RigJoint], List[str]]:
    """The armature's bones as BVH joints, parents first, from its largest root hierarchy.

    Returns the joints and the names of the bones left out (other root hierarchies: a BVH
    file has one root)."""
    bones = armature.data.bones
    roots = [b for b in bones if b.parent is None]
    if not roots:
        raise ArmatureError(f"armature '{armature.name}' has no bones")
    root = max(roots, key=lambda b: len(b.children_recursive))
    curves = _curves(action)
    to_bvh = BLENDER_TO_BVH @ armature.matrix_world
    _, quaternion, scale_xyz = to_bvh.decompose()
    rotation = quaternion.to_matrix()
    scale = sum(scale_xyz) / 3
    if max(scale_xyz) - min(scale_xyz) > 1e-4 * scale:
        raise ArmatureError(f"armature '{armature.name}' has a non-uniform scale {tuple(scale_xyz)}: "
                            f"apply it first (Object > Apply > Scale)")
    joints: List[RigJoint] = []

    def add(bone: bpy.types.Bone, parent: int) -> None:
        animated_location = any((_path(bone.name, "location"), i) in curves for i in range(3))
        head = bone.head_local
        if parent >= 0:
            offset = scale * (rotation @ (head - bones[joints[parent].bone].head_local))
        else:
            offset = to_bvh @ head
        joints.append(RigJoint(
            bone=bone.name, parent=parent, rest=rotation @ bone.matrix_local.to_3x3(), offset=offset,
            scale=scale, end_site=scale * (rotation @ (bone.tail_local - head)) if not bone.children else None,
            has_position=parent < 0 or (not bone.use_connect and animated_location)))
        index = len(joints) - 1
        for child in bone.children:
            add(child, index)

    add(root, -1)
    left_out = [b.name for b in bones if b.name not in {j.bone for j in joints}]
    return joints, left_out


def _basis(pose_bone: bpy.types.PoseBone, curves: Dict[Tuple[str, int], bpy.types.FCurve],
           frame: float) -> Tuple[Matrix, Vector]:
    """The pose-basis rotation (3x3) and location of a bone at `frame` from the action's curves;
    a channel the action does not animate keeps the pose bone's current value."""
    def values(prop: str, current: Sequence[float]) -> List[float]:
        out = []
        for i, value in enumerate(current):
            curve = curves.get((_path(pose_bone.name, prop), i))
            out.append(curve.evaluate(frame) if curve is not None else value)
        return out

    location = Vector(values("location", pose_bone.location))
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        q = Quaternion(values("rotation_quaternion", pose_bone.rotation_quaternion))
        rotation = q.normalized().to_matrix() if q.magnitude > 0 else Matrix.Identity(3)
    elif mode == "AXIS_ANGLE":
        angle, *axis = values("rotation_axis_angle", pose_bone.rotation_axis_angle)
        axis = Vector(axis)
        rotation = Matrix.Rotation(angle, 3, axis.normalized()) if axis.length > 0 else Matrix.Identity(3)
    else:
        rotation = Euler(values("rotation_euler", pose_bone.rotation_euler), mode).to_matrix()
    return rotation, location


def frame_step(scene_fps: float, model_fps: float) -> float:
    """Scene frames per model frame: 1 when the rates agree to SAME_RATE."""
    step = scene_fps / model_fps
    return 1.0 if abs(step - 1.0) <= SAME_RATE else step


def sample_times(action: bpy.types.Action, scene_fps: float, model_fps: float) -> List[float]:
    """The scene frames (fractional when the scene's rate is not the model's) at which the
    action is sampled at the model's frame rate, over the action's frame range."""
    start, end = action.frame_range
    step = frame_step(scene_fps, model_fps)
    count = int(math.floor((end - start) / step + 1e-6)) + 1
    return [start + k * step for k in range(count)]


def action_frames(armature: bpy.types.Object, action: bpy.types.Action, joints: Sequence[RigJoint],
                  times: Sequence[float]) -> List[List[float]]:
    """BVH channel values (centimetres or whatever the armature's units are, degrees) of the
    action at each of `times`, in the joints' channel layout."""
    curves = _curves(action)
    pose_bones = [armature.pose.bones[j.bone] for j in joints]
    previous = [Euler((0.0, 0.0, 0.0), "XYZ") for _ in joints]
    frames = []
    for time in times:
        row: List[float] = []
        for index, (joint, pose_bone) in enumerate(zip(joints, pose_bones)):
            rotation, location = _basis(pose_bone, curves, time)
            if joint.has_position:
                row.extend(joint.offset + joint.scale * (joint.rest @ location))
            euler = (joint.rest @ rotation @ joint.rest.inverted()).to_euler("XYZ", previous[index])
            previous[index] = euler
            row.extend(math.degrees(a) for a in (euler.z, euler.y, euler.x))
        frames.append(row)
    return frames


def _joint_transform(channels: Sequence[str], values: Sequence[float]) -> Tuple[Matrix, Optional[Vector]]:
    """A BVH joint's rotation (channels composed in their order) and position, if it has one."""
    rotation = Matrix.Identity(3)
    position = [None, None, None]
    for name, value in zip(channels, values):
        if name in _AXIS:
            rotation = rotation @ Matrix.Rotation(math.radians(value), 3, _AXIS[name])
        else:
            position["XYZ".index(name[0])] = value
    has_position = any(p is not None for p in position)
    return rotation, Vector([p or 0.0 for p in position]) if has_position else None


def _set_curve(action: bpy.types.Action, bone: str, prop: str, index: int,
               times: Sequence[float], values: Sequence[float]) -> None:
    curve = action.fcurves.new(_path(bone, prop), index=index, action_group=bone)
    curve.keyframe_points.add(len(times))
    curve.keyframe_points.foreach_set("co", [v for pair in zip(times, values) for v in pair])
    for point in curve.keyframe_points:
        point.interpolation = "LINEAR"
    curve.update()


def frames_to_action(armature: bpy.types.Object, joints: Sequence[RigJoint], channels: Sequence[Sequence[str]],
                     frames: Sequence[Sequence[float]], times: Sequence[float], name: str,
                     progress: Optional[Callable[[int], None]] = None) -> bpy.types.Action:
    """A new action (not assigned) keying `frames` (BVH values in `channels` per joint, one
    row per frame) at the scene frames `times` onto the joints' bones, in each pose bone's
    own rotation mode; locations only for joints with position channels."""
    if len(frames) != len(times):
        raise ArmatureError(f"expected one scene frame per output frame, got {len(times)} for {len(frames)}")
    action = bpy.data.actions.new(name)
    width = [len(c) for c in channels]
    starts = [sum(width[:i]) for i in range(len(width))]
    for index, joint in enumerate(joints):
        pose_bone = armature.pose.bones[joint.bone]
        mode = pose_bone.rotation_mode
        rest_inverse = joint.rest.inverted()
        rotations: List[Sequence[float]] = []
        locations: List[Sequence[float]] = []
        previous_euler = Euler((0.0, 0.0, 0.0), mode if mode not in ("QUATERNION", "AXIS_ANGLE") else "XYZ")
        previous_quaternion = Quaternion()
        for row in frames:
            rotation, position = _joint_transform(channels[index], row[starts[index]:starts[index] + width[index]])
            basis = rest_inverse @ rotation @ joint.rest
            if position is not None:
                locations.append(rest_inverse @ (position - joint.offset) / joint.scale)
            if mode in ("QUATERNION", "AXIS_ANGLE"):
                q = basis.to_quaternion()
                if q.dot(previous_quaternion) < 0:
                    q.negate()
                previous_quaternion = q
                if mode == "QUATERNION":
                    rotations.append(q)
                else:
                    axis, angle = q.to_axis_angle()
                    rotations.append((angle, *axis))
            else:
                previous_euler = basis.to_euler(mode, previous_euler)
                rotations.append(previous_euler)
        prop = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
        for i in range(len(rotations[0]) if rotations else 0):
            _set_curve(action, joint.bone, prop, i, times, [r[i] for r in rotations])
        for i in range(3 if locations else 0):
            _set_curve(action, joint.bone, "location", i, times, [v[i] for v in locations])
        if progress is not None:
            progress(index)
    return action
