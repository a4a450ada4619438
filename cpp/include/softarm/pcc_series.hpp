// The two functions the constant-curvature geometry is built from, with their
// derivatives, exact and smooth through zero.
//
//   sinc(x)  = sin(x) / x          (even, sinc(0) = 1)
//   versc(x) = (1 - cos(x)) / x    (odd,  versc(0) = 0)
//
// A segment of length L bent by q has its tip at L * [sinc(q), versc(q)] in its
// base frame. Both closed forms are 0/0 at x = 0 and lose digits to
// cancellation near it, so |x| < kSeriesRadius uses the Taylor series (whose
// truncation error there is below 2e-19 relative) and the rest uses the closed form.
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
// Ten terms: for |x| <= 1 the first one dropped (the series alternate with
// falling terms, so it bounds the error) is below 2e-19 relative for the
// function and each of its three derivatives, far under double rounding.
constexpr int kTerms = 10;

// Coefficients of the series and of its term-wise derivatives as polynomials in
// y = x^2, built at compile time so the run-time evaluation is Horner's rule
// (FMAs, no divisions; derivatives nobody reads are dropped by the compiler).
struct Coefficients {
  double f[kTerms] = {}, d1[kTerms] = {}, d2[kTerms] = {}, d3[kTerms] = {};
};

// sinc(x) = sum_k a_k x^{2k}, a_k = (-1)^k / (2k+1)!:
//   f  = P_f(y),  d1 = x P_d1(y),  d2 = P_d2(y),  d3 = x P_d3(y), with
//   P_f[k] = a_k, P_d1[k] = 2(k+1) a_{k+1}, P_d2[k] = 2(k+1)(2k+1) a_{k+1},
//   P_d3[k] = (2k+4)(2k+3)(2k+2) a_{k+2}.
constexpr Coefficients sincCoefficients() {
  Coefficients c;
  double a[kTerms + 2] = {};
  double term = 1.0;
  for (int k = 0; k < kTerms + 2; ++k) {
    a[k] = term;
    term *= -1.0 / ((2.0 * k + 2.0) * (2.0 * k + 3.0));
  }
  for (int k = 0; k < kTerms; ++k) {
    const double e1 = 2.0 * k + 2.0, e2 = 2.0 * k + 4.0;
    c.f[k] = a[k];
    c.d1[k] = e1 * a[k + 1];
    c.d2[k] = e1 * (e1 - 1.0) * a[k + 1];
    c.d3[k] = e2 * (e2 - 1.0) * (e2 - 2.0) * a[k + 2];
  }
  return c;
}

// versc(x) = sum_k b_k x^{2k+1}, b_k = (-1)^k / (2k+2)!:
//   f  = x P_f(y),  d1 = P_d1(y),  d2 = x P_d2(y),  d3 = P_d3(y), with
//   P_f[k] = b_k, P_d1[k] = (2k+1) b_k, P_d2[k] = (2k+3)(2k+2) b_{k+1},
//   P_d3[k] = (2k+3)(2k+2)(2k+1) b_{k+1}.
constexpr Coefficients verscCoefficients() {
  Coefficients c;
  double b[kTerms + 1] = {};
  double term = 0.5;
  for (int k = 0; k < kTerms + 1; ++k) {
    b[k] = term;
    term *= -1.0 / ((2.0 * k + 3.0) * (2.0 * k + 4.0));
  }
  for (int k = 0; k < kTerms; ++k) {
    const double e = 2.0 * k + 1.0, e1 = 2.0 * k + 3.0;
    c.f[k] = b[k];
    c.d1[k] = e * b[k];
    c.d2[k] = e1 * (e1 - 1.0) * b[k + 1];
    c.d3[k] = e1 * (e1 - 1.0) * (e1 - 2.0) * b[k + 1];
  }
  return c;
}

inline constexpr Coefficients kSinc = sincCoefficients();
inline constexpr Coefficients kVersc = verscCoefficients();

inline double horner(const double (&p)[kTerms], double y) {
  double r = p[kTerms - 1];
  for (int k = kTerms - 2; k >= 0; --k) r = r * y + p[k];
  return r;
}
}  // namespace series_detail

// sin(x)/x = sum_k (-1)^k x^{2k} / (2k+1)!
inline Derivatives3 sincDerivatives(double x) {
  Derivatives3 r;
  if (std::fabs(x) < series_detail::kSeriesRadius) {
    using series_detail::horner;
    using series_detail::kSinc;
    const double y = x * x;
    r.f = horner(kSinc.f, y);
    r.d1 = x * horner(kSinc.d1, y);
    r.d2 = horner(kSinc.d2, y);
    r.d3 = x * horner(kSinc.d3, y);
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
    using series_detail::horner;
    using series_detail::kVersc;
    const double y = x * x;
    r.f = x * horner(kVersc.f, y);
    r.d1 = horner(kVersc.d1, y);
    r.d2 = x * horner(kVersc.d2, y);
    r.d3 = horner(kVersc.d3, y);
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
