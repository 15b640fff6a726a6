// Motion moved from one humanoid rig to another: by world-space bone directions and
// rotations relative to each rig's standing reference pose.
//
// Every mapped joint of the target takes the source joint's rotation since the source's
// reference pose, aligned once so that the two reference poses coincide (a T-pose rig and an
// A-pose rig, or rigs whose bones point along different local axes, come out alike). Then
// each bone (thigh to shin, spine to chest, ..., the pelvis' hip line) is turned the least
// that makes it point where the source's does, so extra joints inside a chain (CMU's
// LHipJoint, Mixamo's Spine1) fold into their neighbours and limbs end where the source's
// do. Joints between two mapped trunk joints of the target (a fourth spine joint, Neck1)
// share the rotation between them; other unmapped joints keep a given clip's rotations (the
// user's own fingers, twist and helper bones) or their reference pose. The pelvis' path is
// scaled by the ratio of leg lengths, heights measured from each clip's floor, and the up
// axis is converted (rig.h's up axis: Z-up files come out Z-up). Bone lengths of the target
// are its own, exactly.
#pragma once

#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/rig.h"

namespace motionstyle {

// A rig with the reference pose retargeting aligns it by, in a common frame (+Y up).
struct RigPose {
  Skeleton skeleton;
  Rig rig;
  Quat to_common = Quat::Identity();  // file coordinates -> common frame (the up axis to +Y)
  std::vector<Quat> local;            // the reference pose's local rotations
  std::vector<Quat> world;            // ... its world rotations in the common frame
  std::vector<Vec3> positions;        // ... its joint positions in the common frame
};

// The rig's reference pose: its rest pose when that stands (legs down from the pelvis, the
// spine up), otherwise `clip`'s first frame (a rest pose lying along an axis, as the bundled
// rig's is).
RigPose MakeRigPose(const Clip& clip, const Rig& rig);

// The same with the reference pose's local rotations given (`local`, one per joint).
RigPose MakeRigPose(const Skeleton& skeleton, const Rig& rig, std::vector<Quat> local);

// Height of `clip`'s floor in the common frame: the lowest any mapped foot or toe joint goes.
double FloorHeight(const Clip& clip, const RigPose& pose);

// Per frame, the height in the common frame of the lowest mapped foot or toe joint, for
// clips on one rig's skeleton (its buffers are reused from call to call).
class FootHeights {
 public:
  explicit FootHeights(const RigPose& pose);
  double Lowest(const Clip& clip, int frame);

 private:
  Quat to_common_;
  std::vector<int> feet_, joints_;
  std::vector<Quat> world_;
  std::vector<Vec3> positions_;
};

// `clip` turned +Y up and scaled to centimetres by its rig (rig.h's up axis and units), on
// its own skeleton: for drawing or measuring rigs of every tool alike.
Clip InCommonFrame(const Clip& clip, const Rig& rig);

// InCommonFrame's inverse: a clip +Y up in centimetres back in the rig's up axis and units.
Clip FromCommonFrame(const Clip& clip, const Rig& rig);

// What retargeting keeps of the target's own motion: the rotations (and translations, pelvis
// excepted) of every joint no role maps, from `clip` (on the target's skeleton) at the
// times `times` (seconds of `clip`, one per frame retargeted; empty: frame for frame).
struct KeepMotion {
  const Clip* clip = nullptr;
  std::vector<double> times;
};

// `from` (on from_pose's skeleton) as motion of to_pose's skeleton, frame for frame at
// from's frame rate. `from_floor` and `to_floor` are FloorHeight()s in the common frame.
Clip Retarget(const Clip& from, const RigPose& from_pose, double from_floor, const RigPose& to_pose, double to_floor,
              const KeepMotion& keep = {});

}  // namespace motionstyle
