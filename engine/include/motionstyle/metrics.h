// Measures of motion quality: how far a clip is from another on the same skeleton, and
// what a converted clip should be judged on by itself (tempo, foot skating, smoothness,
// bone lengths, finiteness).
#pragma once

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

// Mean distance between the world positions of the same joints in `a` and `b`, over the
// frames both have, for the trajectory joint and every joint below it (the joints above it
// carry no motion of their own). In the clips' length unit (cm for the bundled data).
double MeanJointPositionError(const FeatureLayout& layout, const Clip& a, const Clip& b);

// Mean horizontal (XZ) speed, in clip units per second, of each foot (FindFeet) over the
// frames where FootContacts(layout, clip, contact_threshold) has it on the floor: the speed
// from frame f to f + 1 counts when the foot is in contact at f. A planted foot should not
// move, so this is the foot sliding. 0 when there is no contact frame (or no feet).
double FootSkating(const FeatureLayout& layout, const Clip& clip, double contact_threshold = 2.0);

// Mean, over frames and the layout's rotating joints, of the norm of the third finite
// difference of world positions times frame_rate^3: jerk in clip units per s^3, which jitter
// raises far more than it raises position error. 0 for fewer than 4 frames.
double MeanJointJerk(const FeatureLayout& layout, const Clip& clip);

// Largest absolute difference, over every frame of `clip` and every joint below the pelvis,
// between the world distance from the joint to its parent and that bone's length in
// `reference` (the norm of reference.skeleton.offsets[j]). A converter should rotate bones,
// never stretch them. The pelvis (FindTrajectoryJoint) and its ancestors are skipped because
// their translations are the root trajectory, not bones (the bandai "joint_Root" -> Hips
// link spans the walk); on a skeleton whose root is the pelvis that is every non-root joint.
// Both clips must have the same joint count, in the same order.
double MaxBoneLengthError(const Clip& clip, const Clip& reference);

// Every rotation and translation component of `clip` is finite.
bool AllFinite(const Clip& clip);

// The measures above for one clip, in the clip's units.
struct QualityReport {
  double cadence = 0;            // steps per second (Cadence in gait.h)
  double skating = 0;            // FootSkating, units per second
  double jerk = 0;               // MeanJointJerk, units per s^3
  double bone_length_error = 0;  // MaxBoneLengthError against the bone reference, units
  bool finite = true;            // AllFinite
};

// Every field of QualityReport for `clip`; bone lengths are measured against
// `bone_reference` (same joint count), contacts with FootSkating's default threshold
// unless `contact_threshold` is given.
QualityReport MeasureQuality(const FeatureLayout& layout, const Clip& clip, const Clip& bone_reference,
                             double contact_threshold = 2.0);

}  // namespace motionstyle
