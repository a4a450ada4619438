// Motion-capture emulation (SPEC 4): 3D rigid-body poses of the arm's frames
// at the rig's own rate, with latency, Gaussian noise, dropouts and occlusions.
//
// Frame k (x, y, theta in the robot plane) is published as the body
// body_ids[k] (frames with id -1 are not published). Its position is
// x e1 + y e2 + plane_offset e3 (e1, e2 the plane's axes, e3 its normal; xy:
// x, y, z; yz: y, z, x; zx: z, x, y) plus N(0, position_noise^2) on each world
// axis; its orientation is the rotation by theta + N(0, angle_noise^2) about e3
// applied to the rotation taking (x, y, z) to (e1, e2, e3), so the body's
// local x axis points along theta in the plane (mocap_estimator.hpp's reading).
// A frame is dropped whole with probability `dropout`; otherwise each body is
// occluded (tracked = false, position 0, identity orientation) with
// probability `occlusion`. The draws come from one std::mt19937_64 in a fixed
// order, so a seed fixes every sample.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "softarm/model.hpp"
#include "softarm/plant/plant_config.hpp"

namespace softarm::plant {

struct MocapBodySample {
  int32_t id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector4d orientation{1.0, 0.0, 0.0, 0.0};  // w, x, y, z
  bool tracked = true;
};

struct MocapSample {
  int64_t capture_ns = 0;  // the frame's utime (capture time)
  int64_t publish_ns = 0;  // capture + latency
  std::vector<MocapBodySample> bodies;
};

class MocapEmulator {
 public:
  MocapEmulator(const MocapSettings& settings, int n, uint64_t seed);

  // Capture times are k * periodNs(); both rounded to whole nanoseconds.
  int64_t periodNs() const { return period_ns_; }
  int64_t latencyNs() const { return latency_ns_; }
  int numBodies() const { return static_cast<int>(frames_.size()); }

  // Sizes out.bodies (allocates the first time only).
  void prepare(MocapSample& out) const;

  // The frame captured at t_ns from the geometry in `data` (computeSegmentGeometry
  // at the true q). False when the whole frame drops out (out is then unchanged
  // except its times). Never allocates once `out` is prepared.
  bool capture(int64_t t_ns, const Data& data, MocapSample& out);

  uint64_t captured() const { return captured_; }
  uint64_t dropped() const { return dropped_; }
  uint64_t occluded() const { return occluded_; }

 private:
  MocapSettings settings_;
  int64_t period_ns_, latency_ns_;
  std::vector<int> frames_;    // arm frame of each published body
  std::vector<int32_t> ids_;   // its id
  Eigen::Matrix3d axes_;       // columns e1, e2, e3
  Eigen::Vector4d base_rotation_;  // (x, y, z) -> (e1, e2, e3), w x y z
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::normal_distribution<double> normal_{0.0, 1.0};
  uint64_t captured_ = 0, dropped_ = 0, occluded_ = 0;
};

}  // namespace softarm::plant
