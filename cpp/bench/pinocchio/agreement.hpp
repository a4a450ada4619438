// The check that has to pass before anything is timed: softarm's core and the
// Pinocchio chain (pinocchio_arm.hpp) compute the same xi, J_m, Jdot_m,
// C v + B a + G, B, C, G and J, each difference scaled by the natural size of
// its quantity (see agreement.cpp).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace softarm::pinref {

struct Agreement {
  // quantity -> largest scaled difference over every n and state checked
  std::map<std::string, double> worst;
  // n -> largest scaled difference over the quantities at that n
  std::map<int, double> worst_by_n;
  int states_checked = 0;
  double largest() const;
};

// Every n of `sizes` on: the benchmark's arm at its state; the same arm at
// q = 0 exactly and at q_i = +-1e-9 (the series branch); an arm with unequal
// segments, rotational inertias, a displaced and rotated base and a sideways
// gravity at large angles. `mass_scale` is passed to the Pinocchio side only.
Agreement checkAgreement(const std::vector<int>& sizes, double mass_scale = 1.0);

}  // namespace softarm::pinref
