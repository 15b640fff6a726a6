"""Running the real `motionstyle` binary and reading what it writes, for the Python tests.

MOTIONSTYLE_BIN is the binary, MOTIONSTYLE_EXAMPLES the bundled clips (ctest sets both).
"""

import os
import subprocess

BIN = os.environ.get("MOTIONSTYLE_BIN", "")
EXAMPLES = os.environ.get("MOTIONSTYLE_EXAMPLES", "")


def run(*args):
    """stdout of `motionstyle ARGS`; fails the test, with its stderr, when it exits non-zero."""
    result = subprocess.run([BIN, *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise AssertionError(f"motionstyle {' '.join(args)} failed: {result.stderr}")
    return result.stdout


def bvh_motion_value(bvh_path, key):
    """The number after "Frames:" or "Frame Time:" in a BVH file."""
    with open(bvh_path) as f:
        for line in f:
            if line.strip().startswith(key + ":"):
                return float(line.split(":")[1])
    raise AssertionError(f"{bvh_path}: no {key}")


def frame_rate(bvh_path):
    return 1 / bvh_motion_value(bvh_path, "Frame Time")
