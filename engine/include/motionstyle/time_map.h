// The time map file: which source time each output frame of a conversion shows. Written by
// `motionstyle stylize --time-map` and `motionstyle-client stylize --time-map`, read by
// `motionstyle render --time-map` (the viewer then shows the source frame each output frame
// came from). CSV: the header kTimeMapHeader, then one row "frame,output seconds,source
// seconds" per output frame, in frame order from 0.
#pragma once

#include <string>
#include <vector>

namespace motionstyle {

inline constexpr char kTimeMapHeader[] = "output_frame,output_seconds,source_seconds";

// The file's text for an output at `frame_rate` whose frame f shows `source_seconds[f]`.
std::string TimeMapCsv(const std::vector<double>& source_seconds, double frame_rate);

}  // namespace motionstyle
