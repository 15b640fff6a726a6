// What the tests of the converter's gesture and standing terms share: the bundled model, two
// bundled sources (a standing wave goodbye and a normal walk) and the banks of the two bundled
// walking styles, built once per test.
#pragma once

#include <gtest/gtest.h>

#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"
#include "test_data.h"

namespace motionstyle::testing {

struct ExampleStyles : ::testing::Test {
  const Model& model = BundledModel();
  const Clip bye = ExampleClip("dataset-1_bye_active_001.bvh");  // stands while waving
  const Clip walk = ExampleClip("dataset-2_walk_normal_001.bvh");
  const StyleBank active = *BuildStyleBank(model, ExampleClip("dataset-2_walk_active_001.bvh"));
  const StyleBank elderly = *BuildStyleBank(model, ExampleClip("dataset-2_walk_elderly_009.bvh"));

  // Offline Stylize of `source` with `bank` alone.
  Clip StylizedWith(const Clip& source, const StyleBank& bank, const StylizeOptions& options) const {
    return Stylize(model, source, {WeightedStyle(&bank)}, options)->clip;
  }
};

}  // namespace motionstyle::testing
