// The seed's Huber penalty (Eq. 2–3): ½d² for |d| ≤ δ, δ(|d| − ½δ) beyond.
#pragma once
#include <cmath>

namespace jishou {

inline double huber(double d, double delta) {
  const double a = std::abs(d);
  return a <= delta ? 0.5 * a * a : delta * (a - 0.5 * delta);
}

}  // namespace jishou
