// The time map file's format (time_map.h): what stylize --time-map and motionstyle-client
// stylize --time-map write, and render --time-map reads (its reader is exercised on a
// written map by viewer_browser_test.py).
#include "motionstyle/time_map.h"

#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

namespace motionstyle {
namespace {

TEST(TimeMap, HeaderThenOneRowPerOutputFrame) {
  const std::vector<double> source_seconds = {0, 0.0412, 0.0825, 10.7333};
  const std::string csv = TimeMapCsv(source_seconds, 30);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, kTimeMapHeader);
  for (std::size_t f = 0; f < source_seconds.size(); ++f) {
    ASSERT_TRUE(std::getline(in, line)) << "row " << f;
    int frame = -1;
    double output = -1, source = -1;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%lf,%lf", &frame, &output, &source), 3) << line;
    EXPECT_EQ(frame, static_cast<int>(f));
    EXPECT_NEAR(output, f / 30.0, 1e-6);
    EXPECT_NEAR(source, source_seconds[f], 1e-4);
  }
  EXPECT_FALSE(std::getline(in, line));
  EXPECT_EQ(TimeMapCsv({}, 30), std::string(kTimeMapHeader) + "\n");
}

}  // namespace
}  // namespace motionstyle
