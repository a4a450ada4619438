#include "softarm/plant/plant_dynamics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "softarm/articulated_body.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/frame_forces.hpp"
#include "softarm/kinematics.hpp"

namespace softarm::plant {
namespace {

PressureLimits limitsOf(const PlantConfig& c) {
  PressureLimits l;
  l.alpha = c.robot.actuator_gain;
  l.p_min = c.valves.p_min;
  l.p_max = c.valves.p_max;
  // The plant's valves have no bias; only the mapping's tau = alpha (p_a - p_b)
  // is used, and the limits' validation wants p_bias inside the range.
  l.p_bias = c.valves.p_min;
  l.slew_rate = 0.0;
  return l;
}

// Forward dynamics by the articulated-body recursion (O(n)) from this many
// segments on, by the dense B + Cholesky (forwardDynamicsAtGeometry) below it.
// Measured with cpp/bench/model_bench.cpp (BM_ForwardDynamics against
// BM_ForwardDynamics_ABA, `softarm bench`, crossover line of the model section)
// and with thread CPU time on a busy 2-core machine (issue 15): the recursion
// was faster at every n from 1 (113 ns against 198 ns at n = 1, 493 against 809
// at n = 5, 12 us against 252 us at n = 128), so it is used throughout; raise
// this if a quiet measurement ever shows the dense solve ahead at small n.
constexpr int kArticulatedBodyFromSegments = 1;

// The chambers' pressure model: the lag toward the command, or (coupled to a
// valve terminal) the terminal's pressures as given.
ValveLag valvesOf(const PlantConfig& c) {
  if (c.valves.input == ValveInput::kTerminal) return ValveLag::direct(limitsOf(c), c.initial_pressures);
  return ValveLag(limitsOf(c), c.valves.time_constant, c.initial_pressures);
}

}  // namespace

const char* toString(ContactEvent::Kind kind) {
  switch (kind) {
    case ContactEvent::Kind::kOnset: return "onset";
    case ContactEvent::Kind::kRelease: return "release";
    case ContactEvent::Kind::kExit: return "exit";
    case ContactEvent::Kind::kRepress: return "repress";
  }
  return "invalid";
}

PlantDynamics::PlantDynamics(const PlantConfig& config)
    : n_(config.n()),
      model_(config.robot.model),
      data_(model_),
      mapping_(limitsOf(config), config.period),
      valves_(valvesOf(config)),
      friction_(config.friction),
      contact_(config.contact),
      pressures_(Eigen::VectorXd::Zero(2 * config.n())),
      velocities_(Eigen::Matrix2Xd::Zero(2, config.n() + 1)),
      forces_(Eigen::Matrix2Xd::Zero(2, config.n() + 1)),
      tau_(Eigen::VectorXd::Zero(config.n())),
      tau_external_(Eigen::VectorXd::Zero(config.n())) {
  for (const NamedObstacle& o : config.surfaces) surfaces_.push_back(o.surface);
  const int first = contact_.points == ContactPoints::kTip ? n_ : 1;
  for (int k = first; k <= n_; ++k) {
    for (int s = 0; s < static_cast<int>(surfaces_.size()); ++s) {
      pair_frame_.push_back(k);
      pair_surface_.push_back(s);
    }
  }
  modes_.assign(pair_frame_.size(), ContactMode::kOutside);
  pairs_.assign(pair_frame_.size(), PairState{});
}

bool PlantDynamics::setCommand(double t, const Eigen::Ref<const Eigen::VectorXd>& pressures) {
  if (pressures.size() != 2 * n_) {
    throw std::invalid_argument("valve command has " + std::to_string(pressures.size()) +
                                " chambers, the plant has " + std::to_string(2 * n_));
  }
  if (!pressures.allFinite()) throw std::invalid_argument("valve command is not finite");
  return valves_.command(t, pressures);
}

void PlantDynamics::evaluate(const double* y, bool with_friction) {
  const Eigen::Map<const Eigen::VectorXd> q(y, n_), dq(y + n_, n_);
  computeSegmentGeometry(model_, data_, q);
  evaluateAtGeometry(dq, with_friction, false);
}

void PlantDynamics::evaluateAtGeometry(const Eigen::Ref<const Eigen::VectorXd>& dq,
                                       bool with_friction, bool pressing_only) {
  if (pairs_.empty() && !(with_friction && friction_.enabled())) return;
  frameVelocitiesAtGeometry(model_, data_, dq, velocities_);
  const double eps2 = contact_.regularization_velocity * contact_.regularization_velocity;
  for (size_t r = 0; r < pairs_.size(); ++r) {
    PairState& st = pairs_[r];
    const bool pressing = modes_[r] == ContactMode::kPressing;
    if (!pressing) st.force.setZero();
    if (pressing_only && !pressing) continue;
    const int k = pair_frame_[r];
    const Eigen::Vector2d x = data_.p.col(k);
    const Eigen::Vector2d v = velocities_.col(k);
    const SurfacePoint sp = surfaces_[static_cast<size_t>(pair_surface_[r])].closest(x);
    const double vn = sp.normal.dot(v);
    st.phi = -sp.signed_distance;
    st.lambda = contact_.stiffness * st.phi - contact_.damping * vn;
    if (pressing) {
      const Eigen::Vector2d vt = v - vn * sp.normal;
      const double fn = st.lambda;
      st.force = fn * sp.normal - (contact_.friction * fn / std::sqrt(vt.squaredNorm() + eps2)) * vt;
    }
  }
}

void PlantDynamics::addFrictionForces() {
  // Each mass point's friction force acts half at each end frame of its segment.
  const double eps2 = friction_.regularization_velocity * friction_.regularization_velocity;
  const double* mass = model_.masses().data();
  for (int i = 0; i < n_; ++i) {
    const Eigen::Vector2d vc = 0.5 * (velocities_.col(i) + velocities_.col(i + 1));
    const double coulomb = friction_.coulomb * mass[i] * friction_.normal_acceleration;
    const Eigen::Vector2d f =
        -(friction_.viscous[i] + coulomb / std::sqrt(vc.squaredNorm() + eps2)) * vc;
    forces_.col(i) += 0.5 * f;
    forces_.col(i + 1) += 0.5 * f;
  }
}

void PlantDynamics::derivatives(double t, const double* y, double* ydot) {
  const Eigen::Map<const Eigen::VectorXd> q(y, n_), dq(y + n_, n_);
  valves_.pressuresAt(t, pressures_);
  mapping_.torqueFromPressures(pressures_, tau_);
  bool external = false;
  computeSegmentGeometry(model_, data_, q);
  if (friction_.enabled() || !pairs_.empty()) {
    evaluateAtGeometry(dq, true, true);
    forces_.setZero();
    if (friction_.enabled()) {
      addFrictionForces();
      external = true;
    }
    for (size_t r = 0; r < pairs_.size(); ++r) {
      if (modes_[r] != ContactMode::kPressing) continue;
      forces_.col(pair_frame_[r]) += pairs_[r].force;
      external = true;
    }
  }
  if (external) tau_ += frameForcesTransposeTimesAtGeometry(model_, data_, forces_);
  const Eigen::VectorXd& ddq =
      n_ >= kArticulatedBodyFromSegments
          ? articulatedBodyForwardDynamicsAtGeometry(model_, data_, q, dq, tau_)
          : forwardDynamicsAtGeometry(model_, data_, q, dq, tau_);
  for (int i = 0; i < n_; ++i) {
    ydot[i] = dq[i];
    ydot[n_ + i] = ddq[i];
  }
}

void PlantDynamics::rootFunctions(const double* y, double* g) {
  if (pairs_.empty()) return;
  evaluate(y, false);
  for (size_t r = 0; r < pairs_.size(); ++r) {
    const PairState& st = pairs_[r];
    switch (modes_[r]) {
      case ContactMode::kOutside:
        g[2 * r] = st.phi;
        g[2 * r + 1] = 1.0;
        break;
      case ContactMode::kPressing:
        g[2 * r] = st.lambda;
        g[2 * r + 1] = 1.0;
        break;
      case ContactMode::kSeparating:
        g[2 * r] = st.phi;
        g[2 * r + 1] = st.lambda;
        break;
    }
  }
}

void PlantDynamics::rootDirections(int* directions) const {
  for (size_t r = 0; r < modes_.size(); ++r) {
    switch (modes_[r]) {
      case ContactMode::kOutside:
        directions[2 * r] = +1;
        directions[2 * r + 1] = 0;
        break;
      case ContactMode::kPressing:
        directions[2 * r] = -1;
        directions[2 * r + 1] = 0;
        break;
      case ContactMode::kSeparating:
        directions[2 * r] = -1;
        directions[2 * r + 1] = +1;
        break;
    }
  }
}

void PlantDynamics::initializeModes(const double* y) {
  std::fill(modes_.begin(), modes_.end(), ContactMode::kOutside);
  evaluate(y, false);
  for (size_t r = 0; r < pairs_.size(); ++r) {
    if (pairs_[r].phi > 0.0) {
      modes_[r] = pairs_[r].lambda > 0.0 ? ContactMode::kPressing : ContactMode::kSeparating;
    }
  }
}

int PlantDynamics::applyRoots(double t, const int* roots_found, std::vector<ContactEvent>& events) {
  int switches = 0;
  auto emit = [&](size_t r, ContactEvent::Kind kind) {
    events.push_back(ContactEvent{t, kind, pair_frame_[r], pair_surface_[r]});
    ++switches;
  };
  for (size_t r = 0; r < modes_.size(); ++r) {
    const bool a = roots_found[2 * r] != 0, b = roots_found[2 * r + 1] != 0;
    if (!a && !b) continue;
    switch (modes_[r]) {
      case ContactMode::kOutside:
        modes_[r] = ContactMode::kPressing;
        emit(r, ContactEvent::Kind::kOnset);
        break;
      case ContactMode::kPressing:
        emit(r, ContactEvent::Kind::kRelease);
        if (contact_.damping > 0.0) {
          modes_[r] = ContactMode::kSeparating;
        } else {
          // lambda = k_n phi: the force and the penetration vanish together.
          modes_[r] = ContactMode::kOutside;
          emit(r, ContactEvent::Kind::kExit);
        }
        break;
      case ContactMode::kSeparating:
        if (a) {  // leaving the surface wins over a simultaneous (grazing) re-press
          modes_[r] = ContactMode::kOutside;
          emit(r, ContactEvent::Kind::kExit);
        } else {
          modes_[r] = ContactMode::kPressing;
          emit(r, ContactEvent::Kind::kRepress);
        }
        break;
    }
  }
  return switches;
}

void PlantDynamics::contactOutputs(const double* y, ContactOutputs& out) {
  const Eigen::Map<const Eigen::VectorXd> q(y, n_);
  computeSegmentGeometry(model_, data_, q);
  contactOutputsAtGeometry(y, out);
}

void PlantDynamics::contactOutputsAtGeometry(const double* y, ContactOutputs& out) {
  out = ContactOutputs{};
  if (pairs_.empty()) return;
  evaluateAtGeometry(Eigen::Map<const Eigen::VectorXd>(y + n_, n_), false, false);
  for (size_t r = 0; r < pairs_.size(); ++r) {
    const PairState& st = pairs_[r];
    if (st.phi > out.penetration) out.penetration = st.phi;
    if (modes_[r] != ContactMode::kPressing) continue;
    out.in_contact = true;
    out.total_force += st.force;
    if (pair_frame_[r] == n_) out.tip_force += st.force;
  }
}

const Eigen::VectorXd& PlantDynamics::frictionForce(const double* y) {
  evaluate(y, true);
  forces_.setZero();
  if (friction_.enabled()) addFrictionForces();
  tau_external_ = frameForcesTransposeTimesAtGeometry(model_, data_, forces_);
  return tau_external_;
}

}  // namespace softarm::plant
