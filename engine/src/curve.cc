#include "motionstyle/curve.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace motionstyle {

Curve Curve::Constant(double value) { return Curve({{0.0, value}}); }

Curve Curve::Ramp(double from, double to, double start, double duration) {
  return Curve({{start, from}, {start + std::max(duration, 0.0), to}});
}

double Curve::At(double seconds) const {
  if (knots_.empty()) return 0;
  // At a step (two knots at one time) the value after it.
  if (seconds >= knots_.back().first) return knots_.back().second;
  if (seconds <= knots_.front().first) return knots_.front().second;
  const auto after = std::upper_bound(knots_.begin(), knots_.end(), seconds,
                                      [](double t, const std::pair<double, double>& k) { return t < k.first; });
  const auto before = after - 1;
  const double span = after->first - before->first;
  if (span <= 0) return after->second;
  const double a = (seconds - before->first) / span;
  return (1 - a) * before->second + a * after->second;
}

double Curve::Min() const {
  double m = knots_.empty() ? 0 : knots_.front().second;
  for (const auto& k : knots_) m = std::min(m, k.second);
  return m;
}

double Curve::Max() const {
  double m = knots_.empty() ? 0 : knots_.front().second;
  for (const auto& k : knots_) m = std::max(m, k.second);
  return m;
}

std::string Curve::Check() const {
  if (knots_.empty()) return "a curve needs at least one knot";
  for (std::size_t i = 0; i < knots_.size(); ++i) {
    if (!std::isfinite(knots_[i].first) || !std::isfinite(knots_[i].second))
      return absl::StrCat("knot ", i, " is not finite");
    if (i > 0 && knots_[i].first < knots_[i - 1].first)
      return absl::StrCat("knot ", i, " at ", knots_[i].first, " s comes before knot ", i - 1, " at ",
                          knots_[i - 1].first, " s");
  }
  return "";
}

}  // namespace motionstyle
