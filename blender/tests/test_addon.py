"""The Blender add-on in Debian's Blender, headless, against a real motionstyle-server.

    blender --background --factory-startup --python-exit-code 1 --python blender/tests/test_addon.py

(ctest's blender_addon runs exactly that.) The add-on is installed from the build's zip the way
a user installs it (Preferences > Add-ons > Install, into a temporary user scripts folder),
the server is started on 127.0.0.1 with a free port and a temporary style store, and a
bundled clip imported with Blender's own BVH importer is the armature. Checked: the clip sent
is the motion Blender shows and the file's own motion (forward kinematics of the sent BVH
against Blender's posed bone heads and against the file), also for a turned and scaled
object; keys written back are what was sent (decode then encode moves no joint); "Stylize
action" adds a new action on the same armature, the original untouched, with the frame count
the Python client gets for the file (rigid and elastic), rotations that differ from the
original, the hips at the same height, and (elastic) the same joint positions as the client's
output for the file; a registered style id; a scene at 24 frames/s resampled; body parts and the
gesture switch reaching the server (the new action is the client's output for the file with
the same parts, or without gesture keeping on a wave, or with a standing take, and those differ
from the defaults'); the server's errors as ERROR reports with no action added. Exits 1 on any
failure, so Blender failing to start, the zip missing or the server not starting fail the test.
"""
import math
import os
import re
import subprocess
import sys
import tempfile
import time
import traceback
import unittest

import addon_utils
import bpy
from mathutils import Vector


HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SERVER = os.environ.get("MOTIONSTYLE_SERVER", os.path.join(ROOT, "build/server/motionstyle-server"))
ADDON_ZIP = os.environ.get("MOTIONSTYLE_ADDON_ZIP", os.path.join(ROOT, "build/blender/motionstyle_addon.zip"))
EXAMPLES = os.environ.get("MOTIONSTYLE_EXAMPLES", os.path.join(ROOT, "examples"))
SOURCE = os.path.join(EXAMPLES, "dataset-2_walk_normal_001.bvh")
STYLE = os.path.join(EXAMPLES, "dataset-2_walk_active_001.bvh")
WAVE = os.path.join(EXAMPLES, "dataset-1_bye_active_001.bvh")   # a standing wave goodbye
SOURCE_FRAMES = 273  # examples/README.md
ADDON = "motionstyle_addon"


def start_server(store: str, log) -> tuple:
    """motionstyle-server on 127.0.0.1, any free port, styles kept in `store`."""
    server = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--store", store],
                              stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 60
    while time.time() < deadline and server.poll() is None:
        time.sleep(0.05)
        log.seek(0)
        found = re.search(r"listening on (127\.0\.0\.1:\d+)", log.read())
        if found:
            return server, found.group(1)
    log.seek(0)
    server.kill()
    raise RuntimeError(f"motionstyle-server ({SERVER}) did not start: {log.read()}")


def clear_scene() -> None:
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    for collection in (bpy.data.armatures, bpy.data.actions):
        for block in list(collection):
            collection.remove(block)


def python_311_bvh_import() -> None:
    """Debian's blender 3.4.1 runs on Python 3.11, which refuses the 'rU' mode its own BVH
    importer opens files with (ValueError: invalid mode: 'rU'; 'U' was removed in 3.11).
    The importer's module gets an open() that drops the 'U', as the README's fix does."""
    import builtins
    from io_anim_bvh import import_bvh
    if sys.version_info >= (3, 11) and "'rU'" in open(import_bvh.__file__, encoding="utf-8").read():
        import_bvh.open = lambda file, mode="r", *args, **kwargs: builtins.open(
            file, mode.replace("U", ""), *args, **kwargs)


def import_clip(path: str, rotate_mode: str = "NATIVE") -> bpy.types.Object:
    """Blender's BVH importer: a Z-up armature, one key per BVH frame from scene frame 1."""
    python_311_bvh_import()
    result = bpy.ops.import_anim.bvh(filepath=path, rotate_mode=rotate_mode, update_scene_fps=True,
                                     update_scene_duration=True)
    assert result == {"FINISHED"}, result
    armature = bpy.context.active_object
    assert armature.type == "ARMATURE"
    return armature


def snapshot(action: bpy.types.Action) -> list:
    """Every key of every curve: to show an action was not changed."""
    return [(c.data_path, c.array_index, tuple(v for p in c.keyframe_points for v in p.co)) for c in action.fcurves]


def key_counts(action: bpy.types.Action) -> set:
    return {len(c.keyframe_points) for c in action.fcurves}


class AddonTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        for path, what in ((SERVER, "motionstyle-server"), (ADDON_ZIP, "the add-on zip"), (SOURCE, "the example clip")):
            if not os.path.exists(path):
                raise RuntimeError(f"{what} not found at {path}: build first (cmake --build build)")
        cls.temp = tempfile.TemporaryDirectory()
        # Install as a user does, into a user scripts folder of our own.
        os.environ["BLENDER_USER_SCRIPTS"] = os.path.join(cls.temp.name, "scripts")
        started = time.monotonic()
        assert bpy.ops.preferences.addon_install(filepath=ADDON_ZIP, overwrite=True) == {"FINISHED"}
        module = addon_utils.enable(ADDON, default_set=True, handle_error=None)
        if module is None:
            raise RuntimeError(f"{ADDON} did not enable")
        if not module.__file__.startswith(cls.temp.name):
            raise RuntimeError(f"{ADDON} was loaded from {module.__file__}, not from the installed zip")
        cls.addon = module
        from motionstyle_addon import armature_bvh  # noqa: E402 - only importable once installed
        cls.armature_bvh = armature_bvh
        cls.client, _ = module.load_client()
        if not cls.client.__file__.startswith(cls.temp.name):
            raise RuntimeError(f"the client came from {cls.client.__file__}, not from the add-on's lib/")
        print(f"add-on installed and enabled in {time.monotonic() - started:.2f} s")
        cls.log = tempfile.TemporaryFile(mode="w+")
        cls.server, cls.target = start_server(os.path.join(cls.temp.name, "store"), cls.log)
        # The frame counts to expect: what the Python client gets for the source file itself.
        cls.expected, cls.reference = {}, {}
        with cls.client.Client(cls.target, deadline=120) as client:
            for rigid, strength in ((True, 1.0), (False, 0.8)):
                result = client.stylize_bvh(cls.client.read_bvh(SOURCE), STYLE, strength=strength, rigid=rigid)
                cls.expected[rigid], cls.reference[rigid] = len(result.frames), result.frames
            # Rigid references for the parts and the gesture switch (the add-on's settings in setUp).
            cls.reference["lower-body"] = client.stylize_bvh(cls.client.read_bvh(SOURCE), STYLE, rigid=True,
                                                             parts=["lower-body"]).frames
            # The wave with the walk and itself as standing take (its frames all stand).
            cls.reference["standing take"] = client.stylize_bvh(cls.client.read_bvh(WAVE), [STYLE, WAVE], rigid=True,
                                                                stances=["stepping", "standing"]).frames
            for gestures, standing in ((True, True), (False, True), (True, False)):
                cls.reference[("wave", gestures, standing)] = client.stylize_bvh(
                    cls.client.read_bvh(WAVE), STYLE, rigid=True, keep_gestures=gestures, keep_standing=standing).frames
        print(f"the client's frame counts for {os.path.basename(SOURCE)} ({SOURCE_FRAMES} frames): "
              f"rigid {cls.expected[True]}, elastic {cls.expected[False]}")

    @classmethod
    def tearDownClass(cls):
        cls.server.terminate()
        cls.server.wait(timeout=30)
        cls.log.close()
        addon_utils.disable(ADDON)
        cls.temp.cleanup()

    def setUp(self):
        clear_scene()
        self.settings = bpy.context.scene.motionstyle
        self.settings.server = self.target
        self.settings.style_source = "FILE"
        self.settings.style_file = STYLE
        self.settings.strength = 1.0
        self.settings.elastic = False
        self.settings.parts = "whole-body"
        self.settings.parts_custom = ""
        self.settings.keep_gestures = True
        self.settings.keep_standing = True
        self.settings.standing_file = ""

    def stylize(self, armature):
        """Runs the operator; returns the original action, its snapshot and the new action."""
        original = armature.animation_data.action
        before = snapshot(original)
        started = time.monotonic()
        result = bpy.ops.motionstyle.stylize_action()
        print(f"  Stylize action: {time.monotonic() - started:.2f} s")
        self.assertEqual(result, {"FINISHED"})
        styled = armature.animation_data.action
        self.assertIsNot(styled, original)
        self.assertIn(styled.name, bpy.data.actions)
        self.assertEqual(snapshot(original), before, "the original action changed")
        self.assertIn(original.name, bpy.data.actions)
        return original, styled

    def mean_rotation_difference(self, armature, first, second, frames) -> float:
        """Mean angle (degrees) between two actions' bone rotations over bones and frames."""
        ab = self.armature_bvh
        a, b = ab._curves(first), ab._curves(second)
        angles = []
        for pose_bone in armature.pose.bones:
            for frame in frames:
                ra, _ = ab._basis(pose_bone, a, frame)
                rb, _ = ab._basis(pose_bone, b, frame)
                angles.append(math.degrees(ra.to_quaternion().rotation_difference(rb.to_quaternion()).angle))
        return sum(angles) / len(angles)

    def hips_heights(self, armature, action, frames) -> list:
        """Height (world Z, Blender's up) of the Hips bone's head as Blender poses it."""
        armature.animation_data.action = action
        heights = []
        for frame in frames:
            bpy.context.scene.frame_set(int(frame))
            heights.append((armature.matrix_world @ armature.pose.bones["Hips"].head).z)
        return heights

    def joint_positions(self, joints, channels, row) -> list:
        """Forward kinematics of one BVH row: each joint's position."""
        world, at = [], 0
        for joint, names in zip(joints, channels):
            rotation, position = self.armature_bvh._joint_transform(names, row[at:at + len(names)])
            at += len(names)
            local = position if position is not None else Vector(joint.offset)
            if joint.parent < 0:
                world.append((rotation, local))
            else:
                parent_rotation, parent_head = world[joint.parent]
                world.append((parent_rotation @ rotation, parent_head + parent_rotation @ local))
        return [head for _, head in world]

    def worst_against(self, armature, styled, path, reference, every=3) -> float:
        """The largest distance (cm) between a joint of the new action and the same joint of
        `reference`, output frames of the file at `path`, over every `every`th frame."""
        ab = self.armature_bvh
        source = self.client.read_bvh(path)
        joints, _ = ab.rig_joints(armature, styled)
        keyed = ab.action_frames(armature, styled, joints, [1.0 + k for k in range(len(reference))])
        return max((a - b).length for k in range(0, len(reference), every)
                   for a, b in zip(self.joint_positions(joints, [j.channels for j in joints], keyed[k]),
                                   self.joint_positions(source.joints, [j.channels for j in source.joints],
                                                        reference[k])))

    def worst_between(self, path, first, second) -> float:
        """The largest distance (cm) between a joint in two output frame lists of `path`."""
        source = self.client.read_bvh(path)
        channels = [j.channels for j in source.joints]
        return max((a - b).length for k in range(0, min(len(first), len(second)), 3)
                   for a, b in zip(self.joint_positions(source.joints, channels, first[k]),
                                   self.joint_positions(source.joints, channels, second[k])))

    def test_sent_clip_is_the_source_file_and_the_motion_blender_shows(self):
        ab = self.armature_bvh
        source = self.client.read_bvh(SOURCE)
        for mode, turned in (("NATIVE", False), ("QUATERNION", False), ("NATIVE", True)):
            clear_scene()
            armature = import_clip(SOURCE, mode)
            if turned:   # an object transform (an FBX import's Y-up rotation, a scale) is honoured
                armature.rotation_euler = (math.pi / 2, 0.0, 0.7)
                armature.scale = (0.01, 0.01, 0.01)
                bpy.context.view_layer.update()
            action = armature.animation_data.action
            joints, left_out = ab.rig_joints(armature, action)
            self.assertEqual(left_out, [])
            self.assertEqual([j.bone for j in joints], [j.name for j in source.joints])
            times = ab.sample_times(action, bpy.context.scene.render.fps / bpy.context.scene.render.fps_base, 30.0)
            self.assertEqual(len(times), SOURCE_FRAMES)
            frames = ab.action_frames(armature, action, joints, times)
            to_bvh = ab.BLENDER_TO_BVH @ armature.matrix_world
            for frame_index in (0, 57, 140, SOURCE_FRAMES - 1):
                bpy.context.scene.frame_set(int(times[frame_index]))
                sent = self.joint_positions(joints, [j.channels for j in joints], frames[frame_index])
                shown = [to_bvh @ armature.pose.bones[j.bone].head for j in joints]
                # Blender's importer turns the file to Z up; the clip sent is the file again.
                original = self.joint_positions(source.joints, [j.channels for j in source.joints],
                                                source.frames[frame_index])
                for joint, a, b, c in zip(joints, sent, shown, original):
                    self.assertLess((a - b).length, 1e-3 * max(1.0, b.length),
                                    f"{mode} frame {frame_index} {joint.bone}: sent {a}, Blender shows {b}")
                    if not turned:
                        self.assertLess((a - c).length, 1e-3 * max(1.0, c.length),
                                        f"{mode} frame {frame_index} {joint.bone}: sent {a}, the file has {c}")

    def test_keys_written_back_are_the_frames_sent(self):
        ab = self.armature_bvh
        for mode in ("NATIVE", "QUATERNION"):
            clear_scene()
            armature = import_clip(SOURCE, mode)
            action = armature.animation_data.action
            joints, _ = ab.rig_joints(armature, action)
            times = ab.sample_times(action, 30.0, 30.0)
            frames = ab.action_frames(armature, action, joints, times)
            copy = ab.frames_to_action(armature, joints, [j.channels for j in joints], frames, times, "copy")
            self.assertEqual(key_counts(copy), {SOURCE_FRAMES})
            self.assertLess(self.mean_rotation_difference(armature, action, copy, times[::10]), 1e-3)
            again = ab.action_frames(armature, copy, joints, times)
            channels = [j.channels for j in joints]
            worst = max((a - b).length for k in range(0, SOURCE_FRAMES, 7)
                        for a, b in zip(self.joint_positions(joints, channels, frames[k]),
                                        self.joint_positions(joints, channels, again[k])))
            self.assertLess(worst, 1e-3, f"{mode}: a joint moved by {worst} through decode and encode")

    def test_rigid_result_is_a_new_action_with_the_clients_frame_count(self):
        armature = import_clip(SOURCE)
        original, styled = self.stylize(armature)
        expected = self.expected[True]
        self.assertGreaterEqual(expected, SOURCE_FRAMES - 1)   # rigid keeps the timing
        self.assertEqual(key_counts(styled), {expected})
        self.assertEqual(styled.frame_range[:], (1.0, float(expected)))
        self.assertEqual(styled["motionstyle_source_action"], original.name)
        self.assertEqual(styled["motionstyle_style"], "dataset-2_walk_active_001")
        self.assertTrue(original.use_fake_user)
        frames = range(1, SOURCE_FRAMES + 1, 4)
        difference = self.mean_rotation_difference(armature, original, styled, frames)
        print(f"  rigid: mean bone rotation change {difference:.2f} degrees")
        self.assertGreater(difference, 1.0)
        self.assertLess(difference, 30.0)   # a walk still, on the same rig and axes
        source_hips = self.hips_heights(armature, original, frames)
        styled_hips = self.hips_heights(armature, styled, frames)
        mean_source, mean_styled = sum(source_hips) / len(frames), sum(styled_hips) / len(frames)
        print(f"  hips height: source {mean_source:.1f}, styled {mean_styled:.1f} (armature units)")
        self.assertLess(abs(mean_styled - mean_source), 0.1 * mean_source)

    def test_elastic_result_has_the_clients_frame_count(self):
        expected = self.expected[False]
        self.settings.elastic = True
        self.settings.strength = 0.8
        armature = import_clip(SOURCE)
        original, styled = self.stylize(armature)
        print(f"  elastic: {key_counts(styled)} frames, the client's file {expected}")
        self.assertLess(expected, SOURCE_FRAMES)   # the active walk is faster
        self.assertEqual(key_counts(styled), {expected})
        self.assertAlmostEqual(styled.frame_range[1], expected, delta=1e-4)
        # The new action is the server's answer for the file itself: the same joint positions.
        worst = self.worst_against(armature, styled, SOURCE, self.reference[False])
        print(f"  elastic: the new action vs the client's output for the file: worst joint {worst:.4f} cm")
        self.assertLess(worst, 0.5)
        self.assertGreater(self.mean_rotation_difference(armature, original, styled, range(1, expected, 4)), 1.0)

    def test_body_parts_reach_the_server(self):
        self.settings.parts = "lower-body"
        armature = import_clip(SOURCE)
        _, styled = self.stylize(armature)
        self.assertEqual(styled["motionstyle_parts"], "lower-body")
        reference = self.reference["lower-body"]
        self.assertEqual(key_counts(styled), {len(reference)})
        worst = self.worst_against(armature, styled, SOURCE, reference)
        apart = self.worst_between(SOURCE, reference, self.reference[True])
        print(f"  lower-body: the new action vs the client's lower-body output {worst:.4f} cm; "
              f"lower-body vs whole body up to {apart:.1f} cm")
        self.assertLess(worst, 0.5)
        self.assertGreater(apart, 2.0)   # so a dropped setting would fail the line above

    def test_custom_parts_and_their_errors(self):
        self.settings.parts = "CUSTOM"
        self.settings.parts_custom = " lower-body "
        armature = import_clip(SOURCE)
        _, styled = self.stylize(armature)
        self.assertEqual(styled["motionstyle_parts"], "lower-body")
        self.assertLess(self.worst_against(armature, styled, SOURCE, self.reference["lower-body"]), 0.5)
        armature.animation_data.action = bpy.data.actions[styled["motionstyle_source_action"]]
        self.settings.parts_custom = "legs,torso"
        message = self.error(armature)
        self.assertIn("INVALID_ARGUMENT", message)
        self.assertIn("unknown body part 'torso'", message)
        self.settings.parts_custom = ""
        self.assertIn("name the body parts", self.error(armature))

    def test_gesture_and_standing_switches_reach_the_server(self):
        default = self.reference[("wave", True, True)]
        for switched in (("wave", False, True), ("wave", True, False)):
            apart = self.worst_between(WAVE, default, self.reference[switched])
            print(f"  wave: keep gestures, keep standing {switched[1:]} vs the defaults: up to {apart:.1f} cm apart")
            self.assertGreater(apart, 5.0)   # each switch matters on this clip
        for key in (("wave", True, True), ("wave", False, True), ("wave", True, False)):
            clear_scene()
            self.settings.keep_gestures, self.settings.keep_standing = key[1], key[2]
            armature = import_clip(WAVE)
            _, styled = self.stylize(armature)
            self.assertEqual(bool(styled["motionstyle_keep_gestures"]), key[1])
            self.assertEqual(bool(styled["motionstyle_keep_standing"]), key[2])
            worst = self.worst_against(armature, styled, WAVE, self.reference[key])
            print(f"  wave, keep gestures {key[1]}, keep standing {key[2]}: the new action vs the client's "
                  f"output {worst:.4f} cm")
            self.assertLess(worst, 0.5)

    def test_a_standing_take_reaches_the_server(self):
        self.settings.standing_file = WAVE
        armature = import_clip(WAVE)
        _, styled = self.stylize(armature)
        self.assertEqual(styled["motionstyle_standing_take"], os.path.splitext(os.path.basename(WAVE))[0])
        worst = self.worst_against(armature, styled, WAVE, self.reference["standing take"])
        apart = self.worst_between(WAVE, self.reference["standing take"], self.reference[("wave", True, True)])
        print(f"  wave with a standing take: the new action vs the client's output {worst:.4f} cm; "
              f"{apart:.1f} cm from the walk alone")
        self.assertLess(worst, 0.5)
        self.assertGreater(apart, 5.0)
        self.settings.standing_file = "/nonexistent/stand.bvh"
        self.assertIn("standing take not found", self.error(import_clip(WAVE)))

    def test_registered_style_id(self):
        with self.client.Client(self.target) as client:
            style_id = client.register_style(STYLE).style_id
        self.settings.style_source, self.settings.style_id = "ID", style_id
        armature = import_clip(SOURCE)
        _, styled = self.stylize(armature)
        self.assertEqual(key_counts(styled), {self.expected[True]})

    def test_a_24_fps_scene_is_sampled_at_the_models_rate(self):
        armature = import_clip(SOURCE)
        bpy.context.scene.render.fps, bpy.context.scene.render.fps_base = 24, 1.0
        original, styled = self.stylize(armature)
        sent = (SOURCE_FRAMES - 1) * 30 // 24 + 1     # 272 scene frames at 24/s, sampled at 30/s
        (count,) = key_counts(styled)
        print(f"  24 frames/s: {sent} frames sent, {count} keyed over scene frames {styled.frame_range[:]}")
        self.assertIn(count, (sent - 1, sent))        # rigid: as many as the server returns for the file
        self.assertAlmostEqual(styled.frame_range[1], 1 + (count - 1) * 0.8, delta=1e-3)
        self.assertGreater(styled.frame_range[1], original.frame_range[1] - 1.0)

    def error(self, armature) -> str:
        """Runs the operator expecting an ERROR report; returns its text. No action is added."""
        actions = len(bpy.data.actions)
        original = armature.animation_data.action
        with self.assertRaises(RuntimeError) as caught:   # bpy.ops raises on an ERROR report
            bpy.ops.motionstyle.stylize_action()
        self.assertEqual(len(bpy.data.actions), actions)
        self.assertIs(armature.animation_data.action, original)
        message = str(caught.exception)
        print(f"  report: {message.strip()}")
        self.assertTrue(message.startswith("Error:"), message)
        return message

    def test_errors_are_reports(self):
        armature = import_clip(SOURCE)
        self.settings.server = "127.0.0.1:1"
        self.assertIn("cannot reach the motionstyle server at 127.0.0.1:1", self.error(armature))
        self.settings.server = self.target
        self.settings.style_source, self.settings.style_id = "ID", "sty_00000000000000ff"
        self.assertIn("NOT_FOUND", self.error(armature))
        self.settings.style_source = "FILE"
        with tempfile.NamedTemporaryFile("w", suffix=".bvh", delete=False) as bad:
            bad.write("HIERARCHY\nthis is not a BVH file\n")
        try:
            self.settings.style_file = bad.name
            self.assertIn("INVALID_ARGUMENT", self.error(armature))
        finally:
            os.unlink(bad.name)
        self.assertIn("style clip not found", self.error(armature))
        armature.animation_data.action = None
        self.assertIn("has no action", self.error(armature))

    def test_the_models_skeleton_in_metres_comes_back_in_metres(self):
        # Imported at scale 0.01: the model's joint names at a hundredth of its size, which the
        # server detects and converts (it does not take them as centimetres).
        self.settings.style_file = STYLE
        bpy.ops.import_anim.bvh(filepath=SOURCE, global_scale=0.01, update_scene_fps=True)
        armature = bpy.context.active_object
        original, styled = self.stylize(armature)
        frames = range(1, SOURCE_FRAMES + 1, 4)
        source_hips = self.hips_heights(armature, original, frames)
        styled_hips = self.hips_heights(armature, styled, frames)
        mean_source, mean_styled = sum(source_hips) / len(frames), sum(styled_hips) / len(frames)
        print(f"  metres: hips height source {mean_source:.3f}, styled {mean_styled:.3f}")
        self.assertLess(abs(mean_styled - mean_source), 0.1 * mean_source)
        self.assertGreater(self.mean_rotation_difference(armature, original, styled, frames), 1.0)


if __name__ == "__main__":
    started = time.monotonic()
    try:
        outcome = unittest.TextTestRunner(verbosity=2).run(unittest.defaultTestLoader.loadTestsFromTestCase(AddonTest))
        ok = outcome.wasSuccessful() and outcome.testsRun > 0
    except Exception:  # setUpClass errors are reported by the runner; anything else lands here
        traceback.print_exc()
        ok = False
    print(f"blender_addon: {'PASS' if ok else 'FAIL'} in {time.monotonic() - started:.1f} s")
    sys.exit(0 if ok else 1)
