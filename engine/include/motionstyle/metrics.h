// Measures of motion quality that compare clips on the same skeleton.
#pragma once

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

// Mean distance between the world positions of the same joints in `a` and `b`, over the
// frames both have, for the trajectory joint and every joint below it (the joints above it
// carry no motion of their own). In the clips' length unit (cm for the bundled data).
double MeanJointPositionError(const FeatureLayout& layout, const Clip& a, const Clip& b);

}  // namespace motionstyle
