// A value that changes over time: the strength of a style, or one style's weight in a blend.
// Transitions are curves that ramp from one value to another.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace motionstyle {

class Curve {
 public:
  // The same value at every time.
  static Curve Constant(double value);
  // `from` until `start` seconds, then linearly to `to` over `duration` seconds (a step when
  // duration is 0: `to` from `start` itself on), `to` afterwards.
  static Curve Ramp(double from, double to, double start, double duration);
  // Piecewise linear through (seconds, value) knots sorted by time, constant outside them.
  explicit Curve(std::vector<std::pair<double, double>> knots) : knots_(std::move(knots)) {}
  Curve() : Curve(Constant(1)) {}

  double At(double seconds) const;
  double Min() const;
  double Max() const;
  // "" when the knots are sorted by time and finite; otherwise what is wrong.
  std::string Check() const;

 private:
  std::vector<std::pair<double, double>> knots_;
};

}  // namespace motionstyle
