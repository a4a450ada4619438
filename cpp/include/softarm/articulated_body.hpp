// Forward dynamics of the PCC arm in O(n): the articulated-body recursion
// (Featherstone's ABA) on the chain of SPEC 2, B never formed or factored.
//
// Each segment i is one rigid body (the RPPR block's mass point, mass mu_i and
// inertia I_i at the chord midpoint, link angle theta_{i-1} + q_i/2) moved by a
// 1-DoF "joint" q_i whose motion depends on q_i itself: relative to frame i-1,
// frame i turns by dq_i and its origin moves along t_i(q_i); the body turns by
// dq_i/2 and moves along t_i/2. The q -> 0 limits come with t, u from the
// series of pcc_series.hpp (computeSegmentGeometry), so the recursion is
// smooth through q = 0 with no case of its own.
//
// Same equation, same terms as forwardDynamics (dynamics.hpp), which stays as
// the dense reference (and is faster for a few segments: see the crossover in
// docs/BENCHMARKS.md and the plant's choice in plant_dynamics.cpp).
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

// ddq of the full model (elastic, damping, actuation tau and a tip force f_ext)
// in O(n), into data.ddq. No allocation: its workspace is sized in Data.
const Eigen::VectorXd& articulatedBodyForwardDynamics(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& dq, const Eigen::Ref<const Eigen::VectorXd>& tau,
    const Eigen::Vector2d& f_ext = Eigen::Vector2d::Zero());

// The same at the geometry already in `data` (computeSegmentGeometry at q was
// called last), like forwardDynamicsAtGeometry.
const Eigen::VectorXd& articulatedBodyForwardDynamicsAtGeometry(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& dq, const Eigen::Ref<const Eigen::VectorXd>& tau,
    const Eigen::Vector2d& f_ext = Eigen::Vector2d::Zero());

}  // namespace softarm
