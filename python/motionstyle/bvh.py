"""BVH files as animators export them: the hierarchy kept as text, the motion as rows.

Just enough BVH for a client: the joints with their parents, offsets and channels (the
service's Skeleton), the frame time and the channel values per frame. Writing keeps the
input's hierarchy text verbatim, so a result opens in the same tools as its source.
"""
from __future__ import annotations

import dataclasses
import re
from typing import List, Mapping, Optional, Sequence

CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


class BvhError(ValueError):
    """A BVH file that cannot be read: the message names the file, line and what was expected."""


@dataclasses.dataclass
class Joint:
    name: str
    parent: int
    offset: List[float]
    channels: List[str]


@dataclasses.dataclass
class Bvh:
    hierarchy_text: str               # everything before MOTION, as in the file
    joints: List[Joint]
    frame_time: float                 # seconds per frame
    frames: List[List[float]]         # per frame, every channel of every joint in file order

    @property
    def frame_rate(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_channels(self) -> int:
        return sum(len(j.channels) for j in self.joints)


def parse_bvh(text: str, source: str = "<memory>") -> Bvh:
    """Parses BVH text; BvhError("source:line: expected ..., got ...") when it is not BVH."""
    text = text.lstrip("\ufeff")
    motion_at = re.search(r"^\s*MOTION\s*$", text, re.MULTILINE)
    if motion_at is None:
        raise BvhError(f"{source}: expected a MOTION section, got none")
    hierarchy = text[: motion_at.start()]
    joints: List[Joint] = []
    stack: List[int] = []     # per open brace: the joint it belongs to, -1 for an End Site
    pending = None            # the block the next "{" opens: a joint index or -1
    for number, raw in enumerate(hierarchy.splitlines(), start=1):
        words = raw.split()
        if not words:
            continue
        head = words[0]
        if head in ("ROOT", "JOINT"):
            name = raw.strip()[len(head):].strip().rstrip("{").strip()
            parents = [j for j in stack if j >= 0]
            joints.append(Joint(name, parents[-1] if parents else -1, [0.0, 0.0, 0.0], []))
            pending = len(joints) - 1
        elif head == "End":
            pending = -1
        elif head == "OFFSET" and stack and stack[-1] >= 0:
            if len(words) != 4:
                raise BvhError(f"{source}:{number}: expected OFFSET and 3 numbers, got '{raw.strip()}'")
            joints[stack[-1]].offset = [float(v) for v in words[1:]]
        elif head == "CHANNELS" and stack and stack[-1] >= 0:
            names = words[2:]
            if len(names) != int(words[1]) or any(n not in CHANNEL_NAMES for n in names):
                raise BvhError(f"{source}:{number}: expected CHANNELS, a count and that many channel names, "
                               f"got '{raw.strip()}'")
            joints[stack[-1]].channels = names
        if words[-1] == "{" or head == "{":
            if pending is None:
                raise BvhError(f"{source}:{number}: expected ROOT, JOINT or End Site before '{{'")
            stack.append(pending)
            pending = None
        elif head == "}":
            if not stack:
                raise BvhError(f"{source}:{number}: expected a block to close, got '}}'")
            stack.pop()
    if not joints:
        raise BvhError(f"{source}: expected a ROOT joint, got none")
    lines = text[motion_at.end():].splitlines()
    lines = [(n, l) for n, l in enumerate(lines, start=text[: motion_at.end()].count("\n") + 1) if l.strip()]
    if len(lines) < 2 or not lines[0][1].strip().startswith("Frames:") or "Frame Time:" not in lines[1][1]:
        raise BvhError(f"{source}: expected 'Frames:' and 'Frame Time:' after MOTION")
    count = int(lines[0][1].split(":")[1])
    frame_time = float(lines[1][1].split(":")[1])
    if frame_time <= 0:
        raise BvhError(f"{source}:{lines[1][0]}: expected a Frame Time > 0, got {frame_time}")
    channels = sum(len(j.channels) for j in joints)
    frames = []
    for number, line in lines[2 : 2 + count]:
        values = [float(v) for v in line.split()]
        if len(values) != channels:
            raise BvhError(f"{source}:{number}: expected {channels} values, got {len(values)}")
        frames.append(values)
    if len(frames) < count:
        raise BvhError(f"{source}: expected {count} frames as 'Frames:' says, got {len(frames)} (is the file truncated?)")
    return Bvh(hierarchy, joints, frame_time, frames)


def read_bvh(path: str) -> Bvh:
    with open(path, encoding="utf-8") as f:
        return parse_bvh(f.read(), path)


def format_bvh(like: Bvh, frames: Sequence[Sequence[float]], frame_time: float) -> str:
    """BVH text with `like`'s hierarchy and these frames."""
    out = [like.hierarchy_text.rstrip("\n"), "MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time:.7f}"]
    out += [" ".join(f"{v:.6f}" for v in frame) for frame in frames]
    return "\n".join(out) + "\n"


def format_hierarchy(joints: Sequence[Joint], end_sites: Optional[Mapping[int, Sequence[float]]] = None) -> str:
    """The HIERARCHY text of `joints` (parents before children, one root), for a Bvh built in
    memory; `end_sites` gives a leaf joint's End Site offset (default: none written)."""
    children: List[List[int]] = [[] for _ in joints]
    roots = []
    for index, joint in enumerate(joints):
        if joint.parent < 0:
            roots.append(index)
        elif joint.parent >= index:
            raise BvhError(f"joint {joint.name}: expected its parent before it, got parent {joint.parent}")
        else:
            children[joint.parent].append(index)
    if len(roots) != 1:
        raise BvhError(f"expected one root joint, got {len(roots)}")
    lines = ["HIERARCHY"]

    def write(index: int, depth: int) -> None:
        joint, pad = joints[index], "\t" * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {joint.name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET " + " ".join(f"{v:.9g}" for v in joint.offset))
        lines.append(f"{pad}\tCHANNELS {len(joint.channels)} " + " ".join(joint.channels))
        for child in children[index]:
            write(child, depth + 1)
        if not children[index] and end_sites and index in end_sites:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET " + " ".join(f"{v:.9g}" for v in end_sites[index]), f"{pad}\t}}"])
        lines.append(pad + "}")

    write(roots[0], 0)
    return "\n".join(lines) + "\n"
