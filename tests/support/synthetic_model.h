// Models and files made from the project's own synthetic walks, for tests that must run
// without the real motion capture.
#pragma once

#include <string>
#include <vector>

#include "motionstyle/bvh.h"
#include "motionstyle/model.h"
#include "motionstyle/synthetic_motion.h"
#include "motionstyle/training_data.h"

namespace motionstyle::testing {

// A BVH channel layout for SyntheticSkeleton(): root position, then ZXY rotations on every
// joint.
Bvh SyntheticBvhLayout();

// Writes each walk as <folder>/walk_<i>.bvh (the folder is emptied first) and loads them as
// training data with `validation_fraction` held out.
TrainingData WriteAndLoadSyntheticWalks(const std::string& folder, const std::vector<SyntheticWalk>& walks,
                                        double validation_fraction);

// A small autoencoder (hidden 64, latent 16, kernel 15) trained for a few hundred steps on
// synthetic walks of cadences 1.3 to 2.5 steps/s, speeds and turns varied. Trained once per
// process (a few seconds) and shared.
const Model& SyntheticModel();

}  // namespace motionstyle::testing
