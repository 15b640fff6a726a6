"""Motionstyle for Blender: stylise the active armature's action on a motionstyle server.

A panel in the 3D view's sidebar (N, tab "Motionstyle"): the server's address, a style clip
(a BVH file, registered on the server when the button is pressed, or the id of a style
already registered), the strength, whether the result may change timing (elastic), the body
parts the style applies to (the rest keeps the source's motion), an optional standing take of
the style (a BVH file: where the source stands it gives the posture and the upper body, the
style clip the frames where it steps) and whether what the style clip has no counterpart for is kept:
gestures (a wave, a raised hand) and standing still.
"Stylize action" samples the active armature's current action at the server's frame rate, streams it
through the motionstyle Python client, and keys the result into a new action on the same
armature, which becomes the active one; the original action is not changed (it gets a fake
user so that it is kept when the file is saved). The server retargets, so any humanoid rig
works. Errors (server unreachable, a bad style clip, an unknown style id) are Blender reports.

The Python client (`motionstyle`, with its gRPC stubs) ships inside the add-on's zip under
lib/, as the build makes it (build/blender/motionstyle_addon.zip); grpcio and protobuf come
from the Python Blender runs on (Debian's blender: python3-grpcio and python3-protobuf).
"""

import importlib
import os
import sys
import time
import traceback
from types import ModuleType
from typing import Any, List, Optional, Set, Tuple

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, PointerProperty, StringProperty

from . import armature_bvh

bl_info = {
    "name": "Motionstyle",
    "author": "motionstyle",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Motionstyle",
    "description": "Stylise the active armature's action with a style clip on a motionstyle server",
    "category": "Animation",
}

_LIB = os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib")


class StylizeError(Exception):
    """A failure to show the user as an ERROR report, with what went wrong and what to do."""


def load_client() -> Tuple[ModuleType, ModuleType]:
    """The motionstyle client package and grpc: the copy bundled in lib/ first, else one on
    sys.path (PYTHONPATH=build/python when the add-on runs from a source tree)."""
    if os.path.isdir(_LIB) and _LIB not in sys.path:
        sys.path.insert(0, _LIB)
    try:
        grpc = importlib.import_module("grpc")
        importlib.import_module("google.protobuf")
    except ImportError as error:
        raise StylizeError(
            f"the motionstyle add-on needs grpcio and protobuf in Blender's Python ({sys.executable}, "
            f"Python {sys.version.split()[0]}): {error}. Debian's blender: apt-get install python3-grpcio "
            f"python3-protobuf; a blender.org build: '<blender>/<version>/python/bin/python3' -m pip install "
            f"grpcio protobuf") from error
    try:
        client = importlib.import_module("motionstyle")
    except ImportError as error:
        raise StylizeError(
            f"the motionstyle Python client was not found ({error}): install the add-on from "
            f"build/blender/motionstyle_addon.zip, which bundles it, or put build/python on PYTHONPATH") from error
    return client, grpc


def _preferences(context: bpy.types.Context) -> Optional["MotionstylePreferences"]:
    addon = context.preferences.addons.get(__package__ or __name__)
    return addon.preferences if addon is not None else None


class MotionstylePreferences(bpy.types.AddonPreferences):
    """Per-user settings, kept out of .blend files: the server's token and the call timeout."""
    bl_idname = __package__ or __name__

    token: StringProperty(name="Token", subtype="PASSWORD",
                          description="Sent as 'authorization: Bearer <token>' when the server has --auth-token")
    timeout: FloatProperty(name="Timeout (s)", default=300.0, min=1.0,
                           description="Longest time one request to the server may take")

    def draw(self, context: bpy.types.Context) -> None:
        self.layout.prop(self, "token")
        self.layout.prop(self, "timeout")


class MotionstyleSettings(bpy.types.PropertyGroup):
    """The panel's fields, saved with the scene."""
    server: StringProperty(name="Server", default="127.0.0.1:50051",
                           description="The motionstyle server's gRPC address, HOST:PORT")
    style_source: EnumProperty(
        name="Style", default="FILE",
        items=[("FILE", "File", "A BVH clip of the style, any humanoid rig (registered on the server)"),
               ("ID", "Registered id", "The id of a style registered on the server (sty_...)")])
    style_file: StringProperty(name="Style clip", subtype="FILE_PATH",
                               description="BVH file whose manner of moving is transferred")
    style_id: StringProperty(name="Style id", description="A style id the server returned (sty_...)")
    standing_file: StringProperty(name="Standing take", subtype="FILE_PATH",
                                  description="Optional BVH of the same style standing: where the source stands it "
                                              "gives the posture (on the source's own planted legs) and the upper "
                                              "body, the style clip the frames where it steps")
    strength: FloatProperty(name="Strength", default=1.0, min=0.0, max=1.0, subtype="FACTOR",
                            description="How far to move towards the style: 0 the source, 1 the full style")
    elastic: BoolProperty(name="Elastic", default=True,
                          description="Let the style change the timing (cadence); off keeps the source's timing "
                                      "and frame count")
    # The server's body parts (body_mask.h); CUSTOM takes any comma-separated union of them and
    # of the model's joint names, which the server checks.
    parts: EnumProperty(
        name="Parts", default="whole-body",
        description="The body parts the style applies to; the rest of the body keeps the source's motion",
        items=[("whole-body", "Whole body", "The style on every joint"),
               ("lower-body", "Lower body", "Pelvis and legs: the style's gait under the source's upper body"),
               ("upper-body", "Upper body", "Spine and everything above it; the source keeps its steps"),
               ("legs", "Legs", "Thigh to toe, both legs"),
               ("arms", "Arms", "Clavicle to hand, both arms"),
               ("spine-and-head", "Spine and head", "Spine, chest, neck and head"),
               ("CUSTOM", "Custom", "A comma-separated union of parts and model joint names, e.g. 'legs,Spine'")])
    parts_custom: StringProperty(name="Custom parts",
                                 description="Comma-separated parts (whole-body, lower-body, upper-body, legs, "
                                             "left-leg, right-leg, arms, left-arm, right-arm, spine-and-head) "
                                             "and model joint names")
    keep_gestures: BoolProperty(name="Keep gestures", default=True,
                                description="Where the source's hands do something the style clip has no "
                                            "counterpart for (a wave, a raised hand), keep the source's arms; "
                                            "off lets the style take the arms everywhere")
    keep_standing: BoolProperty(name="Keep standing", default=True,
                                description="Where the source stands (its feet do not step), keep its pelvis and "
                                            "legs with the style's stance; off lets a walking style's legs step "
                                            "on the spot")


def _rpc_message(grpc: ModuleType, error: Any, target: str, timeout: float) -> str:
    code = error.code()
    details = error.details() or ""
    if code == grpc.StatusCode.UNAVAILABLE:
        return (f"cannot reach the motionstyle server at {target}: {details} "
                f"(is motionstyle-server running there? the panel's Server field)")
    if code == grpc.StatusCode.DEADLINE_EXCEEDED:
        return f"the motionstyle server at {target} did not finish within {timeout:g} s (add-on preferences: Timeout)"
    return f"the motionstyle server at {target} answered {code.name}: {details}"


class MOTIONSTYLE_OT_stylize_action(bpy.types.Operator):
    """Stylise the active armature's action on the motionstyle server into a new action"""
    bl_idname = "motionstyle.stylize_action"
    bl_label = "Stylize action"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        obj = context.active_object
        return obj is not None and obj.type == "ARMATURE"

    def execute(self, context: bpy.types.Context) -> Set[str]:
        wm = context.window_manager
        try:
            return self._stylize(context)
        except (StylizeError, armature_bvh.ArmatureError) as error:
            self.report({"ERROR"}, str(error))
        except Exception as error:  # noqa: BLE001 - an add-on bug still reaches the user as a report
            traceback.print_exc()
            self.report({"ERROR"}, f"motionstyle: unexpected {type(error).__name__}: {error} (details in the console)")
        finally:
            wm.progress_end()
        return {"CANCELLED"}

    def _stylize(self, context: bpy.types.Context) -> Set[str]:
        settings: MotionstyleSettings = context.scene.motionstyle
        armature = context.active_object
        action = armature.animation_data.action if armature.animation_data else None
        if action is None:
            raise StylizeError(f"armature '{armature.name}' has no action to stylise")
        target = settings.server.strip()
        if not target:
            raise StylizeError("set the motionstyle server's address (HOST:PORT) in the panel")
        if settings.style_source == "FILE":
            style = bpy.path.abspath(settings.style_file)
            if not settings.style_file or not os.path.isfile(style):
                raise StylizeError(f"style clip not found: '{style}' (choose a BVH file in the panel)")
            style_label = os.path.splitext(os.path.basename(style))[0]
        else:
            style = style_label = settings.style_id.strip()
            if not style.startswith("sty_"):
                raise StylizeError(f"expected a registered style id (sty_...), got '{style}'")

        styles, stances = [style], None
        if settings.standing_file:
            standing = bpy.path.abspath(settings.standing_file)
            if not os.path.isfile(standing):
                raise StylizeError(f"standing take not found: '{standing}' (choose a BVH file in the panel, or clear it)")
            styles, stances = [style, standing], ["stepping", "standing"]

        parts = settings.parts_custom.strip() if settings.parts == "CUSTOM" else settings.parts
        if not parts:
            raise StylizeError("Parts is Custom: name the body parts (e.g. 'legs,Spine') in the panel")

        motionstyle, grpc = load_client()
        preferences = _preferences(context)
        timeout = preferences.timeout if preferences else 300.0
        token = (preferences.token or None) if preferences else None
        joints, left_out = armature_bvh.rig_joints(armature, action)
        if left_out:
            self.report({"WARNING"}, f"bones outside the root '{joints[0].bone}' hierarchy are not sent: "
                                     + ", ".join(left_out[:8]) + (" ..." if len(left_out) > 8 else ""))
        render = context.scene.render
        scene_fps = render.fps / render.fps_base
        started = time.monotonic()
        wm = context.window_manager
        try:
            with motionstyle.Client(target, token=token, deadline=timeout) as client:
                model_fps = client.model_info().frame_rate
                times = armature_bvh.sample_times(action, scene_fps, model_fps)
                if len(times) < 2:
                    raise StylizeError(f"action '{action.name}' is one frame long: nothing to stylise")
                bvh_joints = [motionstyle.Joint(j.bone, j.parent, list(j.offset), j.channels) for j in joints]
                end_sites = {i: list(j.end_site) for i, j in enumerate(joints) if j.end_site is not None}
                clip = motionstyle.Bvh(motionstyle.format_hierarchy(bvh_joints, end_sites), bvh_joints,
                                       1.0 / model_fps, armature_bvh.action_frames(armature, action, joints, times))
                wm.progress_begin(0, len(times))
                result = client.stylize_bvh(clip, styles, strength=settings.strength, rigid=not settings.elastic,
                                            parts=None if parts == "whole-body" else [parts] * len(styles),
                                            stances=stances,
                                            keep_gestures=settings.keep_gestures,
                                            keep_standing=settings.keep_standing, name=f"action '{action.name}'",
                                            on_frame=lambda frame: wm.progress_update(min(frame.index, len(times))))
        except grpc.RpcError as error:
            raise StylizeError(_rpc_message(grpc, error, target, timeout)) from error
        except (motionstyle.BvhError, ValueError, OSError) as error:
            raise StylizeError(f"motionstyle: {error}") from error
        if not result.frames:
            raise StylizeError(f"the motionstyle server at {target} returned no frames for action '{action.name}'")

        step = armature_bvh.frame_step(scene_fps, model_fps)
        out_times = [times[0] + k * step for k in range(len(result.frames))]
        styled = armature_bvh.frames_to_action(armature, joints, [j.channels for j in joints], result.frames,
                                               out_times, f"{action.name} ({style_label})")
        styled["motionstyle_source_action"] = action.name
        styled["motionstyle_style"] = style_label
        styled["motionstyle_strength"] = settings.strength
        styled["motionstyle_elastic"] = settings.elastic
        styled["motionstyle_parts"] = parts
        styled["motionstyle_standing_take"] = (os.path.splitext(os.path.basename(settings.standing_file))[0]
                                               if settings.standing_file else "")
        styled["motionstyle_keep_gestures"] = settings.keep_gestures
        styled["motionstyle_keep_standing"] = settings.keep_standing
        styled.use_fake_user = True
        action.use_fake_user = True          # still kept when the file is saved without a user
        armature.animation_data.action = styled
        self.report({"INFO"}, f"'{styled.name}': {len(result.frames)} frames (scene frames {out_times[0]:g}-"
                              f"{out_times[-1]:g}) from {len(times)} sent, in {time.monotonic() - started:.1f} s")
        return {"FINISHED"}


class MOTIONSTYLE_PT_panel(bpy.types.Panel):
    """The add-on's panel in the 3D view's sidebar."""
    bl_label = "Motion style"
    bl_idname = "MOTIONSTYLE_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Motionstyle"

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        settings = context.scene.motionstyle
        layout.prop(settings, "server")
        layout.prop(settings, "style_source", expand=True)
        layout.prop(settings, "style_file" if settings.style_source == "FILE" else "style_id", text="")
        layout.prop(settings, "standing_file")
        layout.prop(settings, "strength", slider=True)
        layout.prop(settings, "elastic")
        layout.prop(settings, "parts")
        if settings.parts == "CUSTOM":
            layout.prop(settings, "parts_custom", text="")
        layout.prop(settings, "keep_gestures")
        layout.prop(settings, "keep_standing")
        obj = context.active_object
        action = obj.animation_data.action if obj and obj.type == "ARMATURE" and obj.animation_data else None
        if action is not None:
            layout.label(text=f"{obj.name}: {action.name}", icon="ACTION")
        else:
            layout.label(text="Select an armature with an action", icon="INFO")
        layout.operator(MOTIONSTYLE_OT_stylize_action.bl_idname, icon="ARMATURE_DATA")


_CLASSES: List[type] = [MotionstylePreferences, MotionstyleSettings, MOTIONSTYLE_OT_stylize_action,
                        MOTIONSTYLE_PT_panel]


def register() -> None:
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.motionstyle = PointerProperty(type=MotionstyleSettings)


def unregister() -> None:
    del bpy.types.Scene.motionstyle
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
