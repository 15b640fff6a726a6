#include "motionstyle/time_map.h"

#include "absl/strings/str_cat.h"

namespace motionstyle {

std::string TimeMapCsv(const std::vector<double>& source_seconds, double frame_rate) {
  std::string csv = absl::StrCat(kTimeMapHeader, "\n");
  for (std::size_t f = 0; f < source_seconds.size(); ++f)
    absl::StrAppend(&csv, f, ",", f / frame_rate, ",", source_seconds[f], "\n");
  return csv;
}

}  // namespace motionstyle
