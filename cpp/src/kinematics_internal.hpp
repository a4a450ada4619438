// Pieces of the kinematics shared with the dynamics, not part of the public API.
#pragma once

#include "softarm/model.hpp"

namespace softarm::detail {

// data.J from the geometry already in data: dp_n/dq_j = t_j + S (p_n - p_j).
void fillTipJacobian(const Model& model, Data& data);

}  // namespace softarm::detail
