"""The Python client against a real motionstyle-server on 127.0.0.1 (started here, any free
port): registration, a whole file stylised, frames streamed as they arrive, NOT_FOUND
recovery, and the server's errors as grpc.RpcError with its code and message."""
import math
import os
import re
import subprocess
import tempfile
import time
import unittest

import grpc

import motionstyle
from motionstyle import Client, read_bvh

SERVER = os.environ.get("MOTIONSTYLE_SERVER", "build/server/motionstyle-server")
EXAMPLES = os.environ.get("MOTIONSTYLE_EXAMPLES", "examples")
SOURCE = os.path.join(EXAMPLES, "dataset-2_walk_normal_001.bvh")
STYLE = os.path.join(EXAMPLES, "dataset-2_walk_active_001.bvh")


class ServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.log = tempfile.TemporaryFile(mode="w+")
        cls.server = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0"], stdout=cls.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        cls.target = None
        while cls.target is None and time.time() < deadline:
            time.sleep(0.05)
            cls.log.seek(0)
            found = re.search(r"listening on (127\.0\.0\.1:\d+)", cls.log.read())
            if found:
                cls.target = found.group(1)
            if cls.server.poll() is not None:
                break
        if cls.target is None:
            cls.log.seek(0)
            cls.server.kill()
            raise RuntimeError("motionstyle-server did not start: " + cls.log.read())

    @classmethod
    def tearDownClass(cls):
        cls.server.terminate()
        cls.server.wait(timeout=30)
        cls.log.close()

    def setUp(self):
        self.client = Client(self.target, deadline=60)
        self.out_dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.client.close()
        self.out_dir.cleanup()

    def test_model_info(self):
        info = self.client.model_info()
        self.assertAlmostEqual(info.frame_rate, 30, places=3)
        self.assertIn("left_thigh", list(info.roles))
        self.assertGreater(info.lookahead_frames, 0)

    def test_register_style_from_a_path_and_from_text(self):
        first = self.client.register_style(STYLE)
        self.assertTrue(first.style_id.startswith("sty_"))
        self.assertEqual(first.name, "dataset-2_walk_active_001")
        with open(STYLE) as f:
            again = self.client.register_style(f.read(), name="active")
        self.assertEqual(again.style_id, first.style_id)

    def test_stylize_file_writes_the_source_rig(self):
        out = os.path.join(self.out_dir.name, "out.bvh")
        result = self.client.stylize_file(SOURCE, STYLE, out, strength=1.0)
        source, written = read_bvh(SOURCE), read_bvh(out)
        self.assertEqual([j.name for j in written.joints], [j.name for j in source.joints])
        self.assertEqual(written.num_channels, source.num_channels)
        self.assertEqual(len(written.frames), len(result.frames))
        self.assertGreater(len(written.frames), 200)  # the active walk is faster: fewer frames
        self.assertLess(len(written.frames), len(source.frames))
        self.assertEqual(result.lookahead_frames, self.client.model_info().lookahead_frames)
        self.assertTrue(all(a <= b for a, b in zip(result.source_times, result.source_times[1:])))
        # Without the server's foot clean-up: the same frames but the feet, and a shorter wait.
        raw = self.client.stylize_file(SOURCE, STYLE, out, strength=1.0, clean_up_feet=False)
        self.assertEqual(len(raw.frames), len(result.frames))
        self.assertLess(raw.lookahead_frames, result.lookahead_frames)
        self.assertNotEqual(raw.frames, result.frames)

    def test_stylize_frames_yields_frames_as_they_arrive(self):
        style = self.client.register_style(STYLE)
        bvh = read_bvh(SOURCE)
        config = {"styles": [{"style_id": style.style_id}], "strength": 0.5,
                  "input_skeleton": motionstyle.skeleton_proto(bvh)}
        seen = 0
        for frame in self.client.stylize_frames(bvh.frames[:120], config):
            self.assertEqual(len(frame.values), 132)
            self.assertEqual(frame.index, seen)
            seen += 1
        self.assertGreater(seen, 60)

    def test_stylize_frames_in_quaternions(self):
        # A game engine's frames: each joint's translation where it has position channels and
        # its rotation as x y z w, converted here from the BVH's Euler channels.
        def quaternion_frame(joints, values):
            out, column = [], 0
            for joint in joints:
                translation, q = list(joint.offset), [0.0, 0.0, 0.0, 1.0]
                for channel in joint.channels:
                    v = values[column]
                    column += 1
                    axis = "XYZ".index(channel[0])
                    if channel.endswith("position"):
                        translation[axis] = v
                        continue
                    half = math.radians(v) / 2
                    r = [0.0, 0.0, 0.0, math.cos(half)]
                    r[axis] = math.sin(half)
                    (x, y, z, w), (a, b, c, d) = q, r  # q * r, the channels in file order
                    q = [w * a + x * d + y * c - z * b, w * b - x * c + y * d + z * a,
                         w * c + x * b - y * a + z * d, w * d - x * a - y * b - z * c]
                if any(ch.endswith("position") for ch in joint.channels):
                    out += translation
                if any(ch.endswith("rotation") for ch in joint.channels):
                    out += q
            return out

        style = self.client.register_style(STYLE)
        bvh = read_bvh(SOURCE)
        frames = [quaternion_frame(bvh.joints, f) for f in bvh.frames[:120]]
        rotating = sum(1 for j in bvh.joints if any(ch.endswith("rotation") for ch in j.channels))
        positioned = sum(1 for j in bvh.joints if any(ch.endswith("position") for ch in j.channels))
        per_frame = 4 * rotating + 3 * positioned
        self.assertEqual(len(frames[0]), per_frame)
        config = {"styles": [{"style_id": style.style_id}], "input_skeleton": motionstyle.skeleton_proto(bvh),
                  "frame_format": "FRAME_FORMAT_QUATERNIONS"}
        out = list(self.client.stylize_frames(frames, config, frames_per_message=8))
        channels = list(self.client.stylize_frames(bvh.frames[:120], dict(config, frame_format="FRAME_FORMAT_CHANNELS"),
                                                   frames_per_message=8))
        self.assertEqual(len(out), len(channels))
        self.assertGreater(len(out), 60)
        for frame in out:
            self.assertEqual(len(frame.values), per_frame)
        # The same motion as the channels stream's, converted: translations to 1e-6, each
        # quaternion a unit one and the same rotation (q or -q).
        for a, b in zip(out[::10], channels[::10]):
            expected, column = quaternion_frame(bvh.joints, b.values), 0
            for joint in bvh.joints:
                if any(ch.endswith("position") for ch in joint.channels):
                    for k in range(3):
                        self.assertAlmostEqual(a.values[column + k], expected[column + k], delta=1e-6)
                    column += 3
                if any(ch.endswith("rotation") for ch in joint.channels):
                    q, e = a.values[column:column + 4], expected[column:column + 4]
                    self.assertAlmostEqual(sum(v * v for v in q), 1, places=9)
                    self.assertGreater(abs(sum(x * y for x, y in zip(q, e))), 1 - 1e-9, joint.name)
                    column += 4
        # Channel values where quaternions are expected: refused, saying what was expected.
        with self.assertRaises(grpc.RpcError) as caught:
            list(self.client.stylize_frames(bvh.frames[:8], config, frames_per_message=8))
        self.assertEqual(caught.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn(f"expected {per_frame} values per frame", caught.exception.details())
        self.assertIn("values in quaternions", caught.exception.details())

    def test_not_found_registers_again_and_retries(self):
        style = self.client.register_style(STYLE)
        self.client._stub.DeleteStyle(motionstyle.pb.DeleteStyleRequest(style_id=style.style_id))
        out = os.path.join(self.out_dir.name, "out.bvh")
        result = self.client.stylize_file(SOURCE, style, out)
        self.assertTrue(result.retried)
        self.assertGreater(len(result.frames), 200)
        # A style this client never registered cannot be recovered: NOT_FOUND with the message.
        with self.assertRaises(grpc.RpcError) as caught:
            self.client.stylize_file(SOURCE, "sty_00000000000000ff", out)
        self.assertEqual(caught.exception.code(), grpc.StatusCode.NOT_FOUND)
        self.assertIn("register it and retry", caught.exception.details())

    def test_layered_styles_on_body_parts(self):
        elderly = os.path.join(EXAMPLES, "dataset-2_walk_elderly_009.bvh")
        out = os.path.join(self.out_dir.name, "layered.bvh")
        result = self.client.stylize_file(SOURCE, [elderly, STYLE], out, parts=["lower-body", "upper-body"])
        self.assertGreater(len(result.frames), 100)
        self.assertEqual(len(read_bvh(out).frames), len(result.frames))
        with self.assertRaises(grpc.RpcError) as caught:
            self.client.stylize_file(SOURCE, STYLE, out, parts=["torso"])
        self.assertEqual(caught.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("unknown body part 'torso'", caught.exception.details())
        with self.assertRaises(ValueError):
            self.client.stylize_file(SOURCE, STYLE, out, parts=["legs", "arms"])

    def test_a_walk_and_a_standing_take_as_one_style(self):
        # The bundled wave stands throughout: with the walk as "stepping" and the wave as
        # "standing" the output is neither the walk's nor the take's alone, and "any" for both
        # is the plain blend.
        wave = os.path.join(EXAMPLES, "dataset-1_bye_active_001.bvh")
        out = os.path.join(self.out_dir.name, "stance.bvh")
        pair = self.client.stylize_file(wave, [STYLE, wave], out, stances=["stepping", "standing"])
        take = self.client.stylize_file(wave, wave, out)
        walk = self.client.stylize_file(wave, STYLE, out)
        blend = self.client.stylize_file(wave, [STYLE, wave], out)
        any_stance = self.client.stylize_file(wave, [STYLE, wave], out, stances=["any", "any"])
        self.assertNotEqual(pair.frames, take.frames)
        self.assertNotEqual(pair.frames, walk.frames)
        self.assertNotEqual(pair.frames, blend.frames)
        self.assertEqual(any_stance.frames, blend.frames)
        with self.assertRaises(ValueError) as caught:
            self.client.stylize_file(wave, [STYLE, wave], out, stances=["stepping", "sitting"])
        self.assertIn("expected any, stepping or standing, got 'sitting'", str(caught.exception))
        with self.assertRaises(ValueError):
            self.client.stylize_file(wave, [STYLE, wave], out, stances=["stepping"])

    def test_a_wave_keeps_its_timing_unless_told_not_to(self):
        wave = os.path.join(EXAMPLES, "dataset-1_bye_active_001.bvh")
        frames = len(read_bvh(wave).frames)
        kept = self.client.stylize_file(wave, STYLE, os.path.join(self.out_dir.name, "kept.bvh"))
        lost = self.client.stylize_file(wave, STYLE, os.path.join(self.out_dir.name, "lost.bvh"), keep_gestures=False)
        # While the hand waves the output keeps the input's timing (and its arm); without the
        # gesture term the walking style's steps stretch it.
        self.assertEqual(len(kept.frames), frames)
        self.assertNotEqual(len(lost.frames), frames)

    def test_errors_carry_the_servers_code_and_message(self):
        with self.assertRaises(grpc.RpcError) as caught:
            self.client.register_style("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 0\n")
        self.assertEqual(caught.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("bvh_text", caught.exception.details())


if __name__ == "__main__":
    unittest.main()
