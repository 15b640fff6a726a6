"""The `motionstyle` command line as a user runs it: the real binary on the bundled clips.

Checked: every subcommand's --help; `info` and `rig`; `stylize` (output and time map),
`evaluate --json` on its result, `reconstruct`; the bundled walk written as another tool
would export it (Mixamo's names under a namespace, metres) through `rig`, `stylize` and
`retarget` both ways, each result on the rig and in the units asked for; and bad input (a
malformed file, a missing one) refused with an exit code and a message naming the file and
line, and no output written.

Run by ctest (tests/CMakeLists.txt) with MOTIONSTYLE_BIN and MOTIONSTYLE_EXAMPLES; what it
writes stays in MOTIONSTYLE_CLI_TEST_DIR for people to look at.
"""

import json
import math
import os
import re
import statistics
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "support"))
from motionstyle_cli import BIN, EXAMPLES, bvh_motion_value, run  # noqa: E402

OUT_DIR = os.environ.get("MOTIONSTYLE_CLI_TEST_DIR", "")
SOURCE = "dataset-2_walk_normal_001.bvh"
STYLE = "dataset-2_walk_active_001.bvh"
SUBCOMMANDS = ["info", "reconstruct", "eval-reconstruction", "train", "evaluate", "render", "stylize", "rig",
               "retarget"]
# The bundled rig's joints under Mixamo's names (joint_Root, above the hips, keeps its own).
MIXAMO = {"Hips": "Hips", "Spine": "Spine", "Chest": "Spine2", "Neck": "Neck", "Head": "Head",
          "Shoulder_L": "LeftShoulder", "UpperArm_L": "LeftArm", "LowerArm_L": "LeftForeArm", "Hand_L": "LeftHand",
          "Shoulder_R": "RightShoulder", "UpperArm_R": "RightArm", "LowerArm_R": "RightForeArm", "Hand_R": "RightHand",
          "UpperLeg_L": "LeftUpLeg", "LowerLeg_L": "LeftLeg", "Foot_L": "LeftFoot", "Toes_L": "LeftToeBase",
          "UpperLeg_R": "RightUpLeg", "LowerLeg_R": "RightLeg", "Foot_R": "RightFoot", "Toes_R": "RightToeBase"}


def joint_names(path):
    with open(path) as f:
        return re.findall(r"^\s*(?:ROOT|JOINT)\s+(\S+)", f.read(), re.M)


def as_mixamo_in_metres(path, out):
    """The BVH at `path` with Mixamo's joint names under "mixamorig:" and every length in metres."""
    with open(path) as f:
        lines = f.read().split("\n")
    text, position = [], []  # position: per channel of a frame, whether it is a length
    motion = False
    for line in lines:
        words = line.split()
        if not motion and words and words[0] in ("ROOT", "JOINT"):
            name = words[1]
            line = line.replace(name, "mixamorig:" + MIXAMO.get(name, name))
        elif not motion and words and words[0] == "OFFSET":
            line = line[:line.index("OFFSET")] + "OFFSET " + " ".join(f"{float(v) / 100:.8g}" for v in words[1:])
        elif not motion and words and words[0] == "CHANNELS":
            position += [c.endswith("position") for c in words[2:]]
        elif words and words[0] == "MOTION":
            motion = True
        elif motion and words and not line.startswith(("Frames", "Frame Time")):
            line = " ".join(f"{float(v) / 100:.8g}" if p else v for v, p in zip(words, position))
        text.append(line)
    with open(out, "w") as f:
        f.write("\n".join(text))


def hips_heights(path):
    """The hips' Yposition channel (the joint whose name ends in "Hips"), every frame."""
    with open(path) as f:
        hierarchy, body = f.read().split("MOTION")
    column, joint = 0, None
    for words in (line.split() for line in hierarchy.split("\n")):
        if words and words[0] in ("ROOT", "JOINT"):
            joint = words[1]
        elif words and words[0] == "CHANNELS":
            if joint.endswith("Hips"):
                column += words[2:].index("Yposition")
                break
            column += int(words[1])
    return [float(line.split()[column]) for line in body.split("\n")
            if line.strip() and not line.startswith(("Frames", "Frame Time"))]


class CommandLineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not BIN or not EXAMPLES:
            raise AssertionError("set MOTIONSTYLE_BIN and MOTIONSTYLE_EXAMPLES (ctest does)")
        cls.out = OUT_DIR or os.path.join(os.getcwd(), "cli_test")
        os.makedirs(cls.out, exist_ok=True)
        cls.source = os.path.join(EXAMPLES, SOURCE)
        cls.style = os.path.join(EXAMPLES, STYLE)

    def path(self, name):
        return os.path.join(self.out, name)

    def test_every_subcommand_has_help(self):
        self.assertIn("Subcommands:", run("--help"))
        for command in SUBCOMMANDS:
            with self.subTest(command=command):
                self.assertIn("Usage:", run(command, "--help"))

    def test_info_and_rig(self):
        info = run("info")
        self.assertIn("joints       22", info)
        self.assertRegex(info, r"id\s+[0-9a-f]{16}")
        rig = run("rig", self.source)
        self.assertRegex(rig, r"pelvis\s+Hips")
        self.assertIn("units: cm", rig)

    def test_stylize_then_evaluate_and_reconstruct(self):
        out, time_map = self.path("stylized.bvh"), self.path("time_map.csv")
        run("stylize", "--source", self.source, "--style", self.style, "--out", out, "--time-map", time_map)
        frames = int(bvh_motion_value(out, "Frames"))
        self.assertGreater(frames, 100)
        self.assertEqual(joint_names(out), joint_names(self.source))
        with open(time_map) as f:
            rows = [line for line in f.read().split("\n")[1:] if line]
        self.assertEqual(len(rows), frames)
        report = json.loads(run("evaluate", out, "--source", self.source, "--style", self.style, "--json"))
        self.assertTrue(report["output"]["finite"])
        self.assertLess(report["output"]["bone_length_error"], 1e-6)
        # The active walk steps faster: the output's cadence moves most of the way to it.
        self.assertGreater(report["cadence_moved_percent"], 50)
        self.assertIn("mean joint-position error", run("reconstruct", "--in", self.source, "--out",
                                                       self.path("reconstructed.bvh")))

    def test_another_tools_rig_in_metres(self):
        mixamo = self.path("walk_mixamo_metres.bvh")
        as_mixamo_in_metres(self.source, mixamo)
        rig = run("rig", mixamo)
        self.assertRegex(rig, r"pelvis\s+mixamorig:Hips")
        self.assertRegex(rig, r"units: m\b")
        hips = statistics.median(hips_heights(mixamo))  # about 0.9 m
        # Stylised on its own rig, in its own units: its joints, its hips as high within 10 cm.
        out = self.path("stylized_mixamo.bvh")
        run("stylize", "--source", mixamo, "--style", self.style, "--out", out)
        self.assertEqual(joint_names(out), joint_names(mixamo))
        heights = hips_heights(out)
        self.assertTrue(all(math.isfinite(h) for h in heights))
        self.assertLess(abs(statistics.median(heights) - hips), 0.1, "metres")
        # Onto the model's skeleton, and from it onto the Mixamo rig (rig to rig).
        on_model = self.path("mixamo_on_model.bvh")
        run("retarget", "--in", mixamo, "--out", on_model)
        self.assertEqual(joint_names(on_model), joint_names(self.source))
        back = self.path("walk_on_mixamo.bvh")
        run("retarget", "--in", self.source, "--to-rig", mixamo, "--out", back)
        self.assertEqual(joint_names(back), joint_names(mixamo))
        # The same skeleton under other names: the walk comes back as high (before RigToRig
        # stood it on the target's floor, 4.2 cm too high).
        self.assertLess(abs(statistics.median(hips_heights(back)) - hips), 0.002, "metres: the hips stand as high")

    def test_a_walk_and_a_standing_take_as_one_style(self):
        # The bundled wave stands throughout: with the active walk as stepping and the wave as
        # standing take, the output is neither the walk's stylisation nor the take's alone (the
        # take's posture on the wave's own planted legs), and --stance any is the plain blend.
        wave = os.path.join(EXAMPLES, "dataset-1_bye_active_001.bvh")
        pair, take, walk = self.path("stance_pair.bvh"), self.path("stance_take.bvh"), self.path("stance_walk.bvh")
        run("stylize", "--source", wave, "--style", self.style, "--stance", "stepping", "--style", wave,
            "--stance", "standing", "--out", pair)
        run("stylize", "--source", wave, "--style", wave, "--out", take)
        run("stylize", "--source", wave, "--style", self.style, "--out", walk)
        blend, any_stance = self.path("stance_blend.bvh"), self.path("stance_any.bvh")
        run("stylize", "--source", wave, "--style", self.style, "--style", wave, "--out", blend)
        run("stylize", "--source", wave, "--style", self.style, "--stance", "any", "--style", wave,
            "--stance", "any", "--out", any_stance)
        def motion(path):
            with open(path) as f:
                return f.read().split("MOTION")[1]
        self.assertNotEqual(motion(pair), motion(take))
        self.assertNotEqual(motion(pair), motion(walk))
        self.assertNotEqual(motion(pair), motion(blend))
        self.assertEqual(motion(any_stance), motion(blend))
        for args, expected in ((["--stance", "standing"], "--stance: expected 2 (one per --style, in order), got 1"),
                               (["--stance", "sitting", "--stance", "any"], "--stance: sitting not in")):
            with self.subTest(args=args):
                result = subprocess.run([BIN, "stylize", "--source", wave, "--style", self.style, "--style", wave,
                                         *args, "--out", self.path("never_stance.bvh")], capture_output=True, text=True)
                self.assertGreater(result.returncode, 0, "an exit code, not a signal")
                self.assertIn(expected, result.stderr)

    def test_bad_input_is_refused_naming_the_file_and_line(self):
        bad = self.path("bad.bvh")
        with open(bad, "w") as f:
            f.write("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n")
        out = self.path("never.bvh")
        for source, expected in ((bad, f"{bad}:4: expected 3 numbers after 'OFFSET', got 2"),
                                 (self.path("missing.bvh"), "missing.bvh")):
            with self.subTest(source=source):
                result = subprocess.run([BIN, "stylize", "--source", source, "--style", self.style, "--out", out],
                                        capture_output=True, text=True)
                self.assertGreater(result.returncode, 0, "an exit code, not a signal")
                self.assertIn(expected, result.stderr)
                self.assertFalse(os.path.exists(out))


if __name__ == "__main__":
    unittest.main()
