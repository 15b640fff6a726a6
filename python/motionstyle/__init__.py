"""motionstyle: a Python client for the motionstyle gRPC service (motionstyle.v1.StyleService).

    from motionstyle import Client
    client = Client("127.0.0.1:50051")
    client.stylize_file("walk.bvh", "proud_walk.bvh", "out.bvh", strength=0.8)

    style = client.register_style("proud_walk.bvh")
    config = {"styles": [{"style_id": style.style_id}], "input_skeleton": skeleton_proto(bvh)}
    for frame in client.stylize_frames(bvh.frames, config):
        engine.apply(frame.values)          # each output frame as soon as the server sends it

Clips may be on any humanoid rig; results come back on the input's rig. Like the C++
client, a style this client registered is registered again and the call retried (up to
three times) when a server answers NOT_FOUND (another replica, or a restarted one).
"""
from __future__ import annotations

import dataclasses
import os
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Union

import grpc

from .bvh import Bvh, BvhError, Joint, format_bvh, format_hierarchy, parse_bvh, read_bvh
from .v1 import style_service_pb2 as pb
from .v1 import style_service_pb2_grpc as pb_grpc

__all__ = ["Client", "StylizeResult", "Bvh", "BvhError", "Joint", "read_bvh", "parse_bvh", "format_bvh",
           "format_hierarchy", "skeleton_proto", "pb"]

MAX_NOT_FOUND_RETRIES = 3
# The stances stylize_bvh takes, by name (the proto's WeightedStyle.stance).
_STANCES = {"any": pb.STANCE_ANY, "stepping": pb.STANCE_STEPPING, "standing": pb.STANCE_STANDING}


@dataclasses.dataclass
class StylizeResult:
    """What stylize_file wrote (stylize_bvh returns): the output frames and the source time each one shows."""
    frames: List[List[float]]
    source_times: List[float]
    lookahead_frames: int
    retried: bool


def skeleton_proto(bvh: Bvh) -> pb.Skeleton:
    """The file's hierarchy as the protocol's Skeleton (a config's input_skeleton)."""
    skeleton = pb.Skeleton()
    for joint in bvh.joints:
        skeleton.joints.add(name=joint.name, parent=joint.parent, offset=joint.offset, channels=joint.channels)
    return skeleton


def _same_layout(skeleton: pb.Skeleton, bvh: Bvh) -> bool:
    if len(skeleton.joints) != len(bvh.joints):
        return False
    return all(a.name == b.name and a.parent == b.parent and list(a.channels) == b.channels
               for a, b in zip(skeleton.joints, bvh.joints))


class Client:
    """A client of one server target ("host:port", "dns:///name:port", "unix:/path.sock").

    `token` is sent as "authorization: Bearer <token>"; `deadline` (seconds) bounds every
    call. Errors are grpc.RpcError with the server's status code and message.
    """

    def __init__(self, target: str = "127.0.0.1:50051", token: Optional[str] = None,
                 deadline: Optional[float] = None, channel: Optional[grpc.Channel] = None):
        self._channel = channel or grpc.insecure_channel(target)
        self._stub = pb_grpc.StyleServiceStub(self._channel)
        self._metadata = (("authorization", f"Bearer {token}"),) if token else ()
        self._deadline = deadline
        self._registered: Dict[str, pb.RegisterStyleRequest] = {}  # style id -> how it was made
        self._model_info: Optional[pb.ModelInfo] = None
        self._lookahead = 0
        self.last_call_retried = False  # the last stream was retried after re-registering

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def model_info(self) -> pb.ModelInfo:
        """The server's model: skeleton and channel layout, frame rate, lookahead, limits."""
        if self._model_info is None:
            self._model_info = self._stub.GetModelInfo(pb.GetModelInfoRequest(), timeout=self._deadline,
                                                       metadata=self._metadata)
        return self._model_info

    def register_style(self, path_or_text: str, name: str = "",
                       rig: Optional[Dict[str, str]] = None) -> pb.StyleInfo:
        """Registers a style clip (a BVH file's path or BVH text, any humanoid rig) and returns
        its StyleInfo; `rig` maps roles to joint names when the naming conventions do not."""
        if "\n" not in path_or_text and os.path.exists(path_or_text):
            with open(path_or_text, encoding="utf-8") as f:
                text = f.read()
            name = name or os.path.splitext(os.path.basename(path_or_text))[0]
        else:
            text = path_or_text
        request = pb.RegisterStyleRequest(bvh_text=text, name=name, rig=pb.RigOptions(roles=rig or {}))
        info = self._stub.RegisterStyle(request, timeout=self._deadline, metadata=self._metadata)
        self._registered[info.style_id] = request
        return info

    def _style_id(self, style: Union[str, pb.StyleInfo]) -> str:
        if isinstance(style, pb.StyleInfo):
            return style.style_id
        if style.startswith("sty_") and not os.path.exists(style):
            return style
        return self.register_style(style).style_id

    def _recover(self, error: grpc.RpcError, ids: Sequence[str]) -> bool:
        """Re-registers the styles this client made when the server lost them."""
        if error.code() != grpc.StatusCode.NOT_FOUND:
            return False
        recovered = False
        for style_id in ids:
            if style_id in self._registered:
                self._stub.RegisterStyle(self._registered[style_id], timeout=self._deadline, metadata=self._metadata)
                recovered = True
        return recovered

    def stylize_frames(self, frames: Sequence[Sequence[float]], config: Union[pb.StylizeConfig, dict],
                       frames_per_message: int = 1) -> Iterator[pb.OutputFrame]:
        """Streams `frames` (channel values per frame, in the model's layout or the config's
        input_skeleton) and yields each output frame as it arrives. `config` is a StylizeConfig
        or a dict of its fields ({"styles": [{"style_id": ...}], "strength": 0.7, ...}). On
        NOT_FOUND before any output, registers this client's styles again and retries."""
        if isinstance(config, dict):
            config = pb.StylizeConfig(**config, has_strength="strength" in config)
        ids = [s.style_id for s in config.styles]
        frames = [list(f) for f in frames]
        for attempt in range(MAX_NOT_FOUND_RETRIES + 1):
            yielded = False
            try:
                for frame in self._stream(frames, config, frames_per_message):
                    yielded = True
                    yield frame
                return
            except grpc.RpcError as error:
                if yielded or attempt == MAX_NOT_FOUND_RETRIES or not self._recover(error, ids):
                    raise
                self.last_call_retried = True

    def _stream(self, frames: List[List[float]], config: pb.StylizeConfig, per_message: int):
        def requests():
            yield pb.StylizeRequest(config=config)
            for first in range(0, len(frames), per_message):
                chunk = frames[first:first + per_message]
                yield pb.StylizeRequest(frames=pb.Frames(count=len(chunk), values=[v for f in chunk for v in f]))
        for response in self._stub.Stylize(requests(), timeout=self._deadline, metadata=self._metadata):
            yield from response.frames
            if response.HasField("started"):
                self._lookahead = response.started.lookahead_frames

    def stylize_file(self, source: str, style: Union[str, pb.StyleInfo, Sequence[Union[str, pb.StyleInfo]]],
                     out: str, *, weights: Optional[Sequence[float]] = None, strength: Optional[float] = None,
                     rigid: bool = False, low_latency: bool = False, clean_up_feet: bool = True, keep_gestures: bool = True,
                     keep_standing: bool = True,
                     frames_per_message: int = 8, rig: Optional[Dict[str, str]] = None,
                     parts: Optional[Sequence[str]] = None, stances: Optional[Sequence[str]] = None) -> StylizeResult:
        """Stylises the BVH file `source` (any humanoid rig, at the model's frame rate) with one
        style or a blend (ids, StyleInfos or BVH files, registered first) and writes `out` with
        the source's hierarchy and channels. `rig` maps the source's roles when needed;
        `clean_up_feet=False` leaves the feet to your own IK (a shorter lookahead);
        `keep_gestures=False` lets the style take the arms everywhere, waves and raises too;
        `keep_standing=False` lets the style's legs step where the source stands; `parts`
        gives each style its body parts ("lower-body", "legs,arms", ...; the proto's
        WeightedStyle.parts), the rest of the body keeping the source's motion; `stances`
        says which source frames each style is for ("any", "stepping" or "standing"; the
        proto's WeightedStyle.stance): a style's walk as "stepping" beside a standing take of
        it as "standing" gives the frames where the source stands the standing take."""
        bvh = read_bvh(source)
        result = self.stylize_bvh(bvh, style, weights=weights, strength=strength, rigid=rigid, parts=parts,
                                  stances=stances,
                                  low_latency=low_latency, clean_up_feet=clean_up_feet, keep_gestures=keep_gestures,
                                  keep_standing=keep_standing,
                                  frames_per_message=frames_per_message, rig=rig, name=source)
        with open(out, "w", encoding="utf-8") as f:
            f.write(format_bvh(bvh, result.frames, bvh.frame_time))
        return result

    def stylize_bvh(self, bvh: Bvh, style: Union[str, pb.StyleInfo, Sequence[Union[str, pb.StyleInfo]]], *,
                    weights: Optional[Sequence[float]] = None, strength: Optional[float] = None,
                    rigid: bool = False, low_latency: bool = False, clean_up_feet: bool = True, keep_gestures: bool = True,
                    keep_standing: bool = True, frames_per_message: int = 8, rig: Optional[Dict[str, str]] = None, name: str = "the clip",
                    on_frame: Optional[Callable[[pb.OutputFrame], None]] = None,
                    parts: Optional[Sequence[str]] = None, stances: Optional[Sequence[str]] = None) -> StylizeResult:
        """stylize_file on a clip in memory (read_bvh, parse_bvh, or built by a tool such as the
        Blender add-on): returns the output frames, in `bvh`'s hierarchy and channel layout,
        without writing a file. `name` labels the clip in error messages; `on_frame` is called
        with each output frame as it arrives (a progress bar)."""
        info = self.model_info()
        if abs(bvh.frame_rate - info.frame_rate) > 1e-3 * info.frame_rate:
            raise ValueError(f"{name}: {bvh.frame_rate:g} frames/s, the server's model takes {info.frame_rate:g}: "
                             f"resample it first (motionstyle-client stylize does)")
        styles = [style] if isinstance(style, (str, pb.StyleInfo)) else list(style)
        if parts is not None and len(parts) != len(styles):
            raise ValueError(f"parts: expected {len(styles)} (one per style), got {len(parts)}")
        if stances is not None and len(stances) != len(styles):
            raise ValueError(f"stances: expected {len(styles)} (one per style), got {len(stances)}")
        for stance in stances or []:
            if stance not in _STANCES:
                raise ValueError(f"stances: expected any, stepping or standing, got {stance!r}")
        config = pb.StylizeConfig(rigid=rigid, low_latency=low_latency, no_foot_cleanup=not clean_up_feet,
                                  no_gesture_keeping=not keep_gestures, no_standing_keeping=not keep_standing)
        for i, s in enumerate(styles):
            config.styles.add(style_id=self._style_id(s), weight=weights[i] if weights else 1.0,
                              parts=parts[i] if parts else "", stance=_STANCES[stances[i]] if stances else pb.STANCE_ANY)
        if strength is not None:
            config.strength, config.has_strength = strength, True
        if not _same_layout(info.skeleton, bvh):
            config.input_skeleton.CopyFrom(skeleton_proto(bvh))
        if rig:
            config.input_rig.CopyFrom(pb.RigOptions(roles=rig))
        frames: List[List[float]] = []
        times: List[float] = []
        self._lookahead = 0
        self.last_call_retried = False
        for frame in self.stylize_frames(bvh.frames, config, frames_per_message):
            frames.append(list(frame.values))
            times.append(frame.source_time)
            if on_frame is not None:
                on_frame(frame)
        return StylizeResult(frames, times, self._lookahead, self.last_call_retried)
