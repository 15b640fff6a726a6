// What `render --html` puts into its pages, embedded into the binary at build time
// (viewer/embed_assets.cmake generates the definitions), so the binary writes
// self-contained pages wherever it runs, with nothing to find on disk.
#pragma once

#include <string_view>

namespace motionstyle::cli {

struct ViewerAssets {
  std::string_view page;             // viewer/viewer.html: the page with its @...@ markers
  std::string_view three_js;         // three.js, minified (Debian's libjs-three)
  std::string_view orbit_controls;   // its examples/js/controls/OrbitControls.js (global THREE)
  std::string_view three_version;    // three.js's REVISION, e.g. "111"
  std::string_view three_licence;    // the package's copyright file: three.js's licence (Expat)
};

// The embedded assets. None contains "</script" (checked at build time), so each can stand
// inside a <script> element; the licence contains no "-->", so it can stand in a comment.
const ViewerAssets& EmbeddedViewerAssets();

}  // namespace motionstyle::cli
