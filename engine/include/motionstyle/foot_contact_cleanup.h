// A clean-up pass for foot sliding, which the style converter does not prevent (METHOD.md,
// known limits): the autoencoder blurs the stance, and swapped steps move at the source's
// speed. Contacts are read on the clip itself; during each, the foot is pulled toward where
// it stood at the contact's middle with two-bone IK on the leg, the pull fading in before
// the contact and out after it, so the leg never snaps. Only the hip and knee
// rotations change (the ankle keeps its world orientation), so bone lengths stay exact. The
// knee stays a hinge: it turns about its own flexion axis (the axis of the layout's mean
// knee rotation, FeatureLayout::reference) and the hip takes the rest; a layout without one
// (identity references) bends the knee in the plane of the leg and the walking direction.
#pragma once

#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

struct FootCleanupOptions {
  double contact_threshold = 2.0;  // height above the foot's floor that counts as contact
  // Pull during a contact: 1 pins the foot; less leaves part of the slide. Full pinning
  // overshoots (real feet roll and pivot: real walks "skate" about 25 cm/s by this measure),
  // so the default pulls half way (it lands near real skating; see bench/RESULTS.md).
  double strength = 0.5;
  int min_contact_frames = 3;      // shorter touches are left alone
  // Largest correction (clip units, cm for the bundled data). A foot that glides far along
  // the floor would otherwise have the leg yanked back toward an anchor it left long ago.
  double max_correction = 10.0;
  int ramp_frames = 3;             // frames before and after a contact over which the pull fades
};

// `clip` with its feet (gait.h FindFeet) pinned during contacts. Clips on the layout's
// skeleton (names; any proportions). `weight`, when not empty, scales the pull per frame
// (one value per frame: the converter passes its strength, so strength 0 is left alone). A
// skeleton without two-bone legs below the trajectory joint is returned unchanged.
Clip CleanUpFootContacts(const FeatureLayout& layout, const Clip& clip, const FootCleanupOptions& options,
                         const std::vector<double>& weight = {});

}  // namespace motionstyle
