// A clip streamed through a StreamStylizer in messages of a few frames, as a client sends it:
// the output frames as a clip, the source time of each, and how long the longest waited.
#pragma once

#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/stream_stylizer.h"
#include "motionstyle/stylizer.h"

namespace motionstyle::testing {

struct Streamed {
  Clip clip;                        // on the source's skeleton and at its frame rate
  std::vector<double> source_time;  // per output frame, seconds
  // Source frames an output frame waited for beyond the one it shows (the most of any).
  int worst_wait = 0;
};

// `source` pushed in messages of `chunk` frames, then Finish. Push errors fail the test.
Streamed StreamClip(StreamStylizer& stream, const Clip& source, int chunk);

// The one converter core: with the stream's own causal choices off (content term,
// smoothing, foot clean-up), a stream of `source` given its statistics from the first frame
// (SourceStatisticsOf) is Stylize's result to float precision, in 1- and 8-frame messages,
// and no output frame waits past the lookahead. Failures are test failures.
void ExpectStreamIsOffline(const Model& model, const Clip& source, const std::vector<WeightedStyle>& styles);

}  // namespace motionstyle::testing
