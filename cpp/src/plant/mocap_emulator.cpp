#include "softarm/plant/mocap_emulator.hpp"

#include <cmath>

#include "seeding.hpp"

namespace softarm::plant {
namespace {

// Hamilton product of quaternions (w, x, y, z).
Eigen::Vector4d multiply(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

}  // namespace

MocapEmulator::MocapEmulator(const MocapSettings& settings, int n, uint64_t seed)
    : settings_(settings),
      period_ns_(std::llround(1e9 / settings.rate)),
      latency_ns_(std::llround(settings.latency * 1e9)) {
  seedEngine(rng_, seed, kMocapStream);
  for (int k = 0; k <= n; ++k) {
    const int32_t id = settings.body_ids[static_cast<size_t>(k)];
    if (id < 0) continue;
    frames_.push_back(k);
    ids_.push_back(id);
  }
  switch (settings.plane) {
    case RobotPlane::kXY:
      axes_ = Eigen::Matrix3d::Identity();
      base_rotation_ = {1.0, 0.0, 0.0, 0.0};
      break;
    case RobotPlane::kYZ:  // x->y, y->z, z->x: 120 degrees about (1, 1, 1)
      axes_ << 0, 0, 1, 1, 0, 0, 0, 1, 0;
      base_rotation_ = {0.5, 0.5, 0.5, 0.5};
      break;
    case RobotPlane::kZX:  // x->z, y->x, z->y: 240 degrees about (1, 1, 1)
      axes_ << 0, 1, 0, 0, 0, 1, 1, 0, 0;
      base_rotation_ = {0.5, -0.5, -0.5, -0.5};
      break;
  }
}

void MocapEmulator::prepare(MocapSample& out) const {
  out.bodies.resize(frames_.size());
}

bool MocapEmulator::capture(int64_t t_ns, const Data& data, MocapSample& out) {
  out.capture_ns = t_ns;
  out.publish_ns = t_ns + latency_ns_;
  ++captured_;
  if (uniform_(rng_) < settings_.dropout) {
    ++dropped_;
    return false;
  }
  const Eigen::Vector3d e3 = axes_.col(2);
  for (size_t b = 0; b < frames_.size(); ++b) {
    const int k = frames_[b];
    MocapBodySample& body = out.bodies[b];
    body.id = ids_[b];
    // Every draw is taken whatever the outcome, so the noise of one body does
    // not depend on whether another was occluded.
    const bool occluded = uniform_(rng_) < settings_.occlusion;
    const Eigen::Vector3d noise(normal_(rng_), normal_(rng_), normal_(rng_));
    const double angle_noise = normal_(rng_);
    if (occluded) {
      ++occluded_;
      body.tracked = false;
      body.position.setZero();
      body.orientation = {1.0, 0.0, 0.0, 0.0};
      continue;
    }
    body.tracked = true;
    body.position = data.p(0, k) * axes_.col(0) + data.p(1, k) * axes_.col(1) +
                    settings_.plane_offset * e3 + settings_.position_noise * noise;
    const double half = 0.5 * (data.theta[k] + settings_.angle_noise * angle_noise);
    const Eigen::Vector4d about_normal(std::cos(half), std::sin(half) * e3.x(),
                                       std::sin(half) * e3.y(), std::sin(half) * e3.z());
    body.orientation = multiply(about_normal, base_rotation_);
  }
  return true;
}

}  // namespace softarm::plant
