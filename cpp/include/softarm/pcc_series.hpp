// The two functions the constant-curvature geometry is built from, with their
// derivatives, exact and smooth through zero.
//
//   sinc(x)  = sin(x) / x          (even, sinc(0) = 1)
//   versc(x) = (1 - cos(x)) / x    (odd,  versc(0) = 0)
//
// A segment of length L bent by q has its tip at L * [sinc(q), versc(q)] in its
// base frame. Both closed forms are 0/0 at x = 0 and lose digits to
// cancellation near it, so |x| < kSeriesRadius uses the Taylor series (whose
// truncation error there is below 1e-25) and the rest uses the closed form.
// No clamp, no epsilon offset: the two branches agree to rounding at the seam.
#pragma once

#include <cmath>

namespace softarm {

// Value and first three derivatives of a scalar function at one point.
struct Derivatives3 {
  double f = 0.0;
  double d1 = 0.0;
  double d2 = 0.0;
  double d3 = 0.0;
};

namespace series_detail {
constexpr double kSeriesRadius = 1.0;
constexpr int kTerms = 13;  // x^24 / 25! < 1e-25 at |x| = 1
}  // namespace series_detail

// sin(x)/x = sum_k (-1)^k x^{2k} / (2k+1)!
inline Derivatives3 sincDerivatives(double x) {
  Derivatives3 r;
  if (std::fabs(x) < series_detail::kSeriesRadius) {
    // Term-wise derivatives of c_k x^{2k}; x^{2k-3} is formed as x * x^{2k-4}
    // so that nothing is divided by x.
    const double x2 = x * x;
    double c = 1.0;      // c_k = (-1)^k / (2k+1)!
    double x2k = 1.0;    // x^{2k}
    double x2km2 = 0.0;  // x^{2k-2}
    double x2km4 = 0.0;  // x^{2k-4}
    for (int k = 0; k < series_detail::kTerms; ++k) {
      const double e = 2.0 * k;
      r.f += c * x2k;
      if (k >= 1) {
        r.d1 += c * e * x * x2km2;
        r.d2 += c * e * (e - 1.0) * x2km2;
      }
      if (k >= 2) r.d3 += c * e * (e - 1.0) * (e - 2.0) * x * x2km4;
      x2km4 = x2km2;
      x2km2 = x2k;
      x2k *= x2;
      c *= -1.0 / ((e + 2.0) * (e + 3.0));
    }
    return r;
  }
  const double s = std::sin(x), c = std::cos(x);
  const double i1 = 1.0 / x, i2 = i1 * i1, i3 = i2 * i1, i4 = i2 * i2;
  r.f = s * i1;
  r.d1 = c * i1 - s * i2;
  r.d2 = -s * i1 - 2.0 * c * i2 + 2.0 * s * i3;
  r.d3 = -c * i1 + 3.0 * s * i2 + 6.0 * c * i3 - 6.0 * s * i4;
  return r;
}

// (1-cos x)/x = sum_k (-1)^k x^{2k+1} / (2k+2)!
inline Derivatives3 verscDerivatives(double x) {
  Derivatives3 r;
  if (std::fabs(x) < series_detail::kSeriesRadius) {
    const double x2 = x * x;
    double c = 0.5;      // e_0 = 1/2!
    double x2k = 1.0;    // x^{2k}
    double x2km2 = 0.0;  // x^{2k-2} (k >= 1)
    for (int k = 0; k < series_detail::kTerms; ++k) {
      const double e = 2.0 * k + 1.0;  // exponent of x
      r.f += c * x * x2k;
      r.d1 += c * e * x2k;
      if (k >= 1) {
        r.d2 += c * e * (e - 1.0) * x * x2km2;
        r.d3 += c * e * (e - 1.0) * (e - 2.0) * x2km2;
      }
      x2km2 = x2k;
      x2k *= x2;
      c *= -1.0 / ((e + 2.0) * (e + 3.0));
    }
    return r;
  }
  const double s = std::sin(x), c = std::cos(x), omc = 1.0 - c;
  const double i1 = 1.0 / x, i2 = i1 * i1, i3 = i2 * i1, i4 = i2 * i2;
  r.f = omc * i1;
  r.d1 = s * i1 - omc * i2;
  r.d2 = c * i1 - 2.0 * s * i2 + 2.0 * omc * i3;
  r.d3 = -s * i1 - 3.0 * c * i2 + 6.0 * s * i3 - 6.0 * omc * i4;
  return r;
}

}  // namespace softarm
